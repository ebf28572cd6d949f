"""python3 -m numfrac_plot FIGURE DIR [options]: draws one of numfrac's figures from the CSV files in DIR.

Exit status: 0 drawn; 2 bad arguments or input files (one line naming the file and line); 3 matplotlib is
not installed for this interpreter.
"""
import argparse
import importlib
import sys

from . import FIGURE_MODULES


def main(argv):
    try:
        from . import core

        for name in FIGURE_MODULES:
            importlib.import_module("." + name, __package__)
    except ImportError as e:
        missing = (e.name or "").split(".")[0]
        if missing in ("matplotlib", "numpy"):
            print("numfrac_plot: %s is not installed for %s (Debian: apt install python3-matplotlib)"
                  % (missing, sys.executable), file=sys.stderr)
            return 3
        raise
    parser = argparse.ArgumentParser(prog="python3 -m numfrac_plot", description=__doc__.splitlines()[0])
    figures = parser.add_subparsers(dest="figure", required=True, metavar="FIGURE")
    for name, (help_text, options, _, doc) in sorted(core.FIGURES.items()):
        sub = figures.add_parser(name, help=help_text, description=help_text + ". " + (doc or ""))
        sub.add_argument("directory", metavar="DIR", help="the folder holding the CSV files")
        sub.add_argument("--out", help="the PNG to write (default: the figure's name in DIR)")
        for flags, keywords in options:
            sub.add_argument(*flags, **keywords)
    args = vars(parser.parse_args(argv))
    draw = core.FIGURES[args.pop("figure")][2]
    try:
        path, summary = draw(**args)
    except core.InputError as e:
        print("numfrac_plot: %s" % e, file=sys.stderr)
        return 2
    print("wrote %s: %s" % (path, summary))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
