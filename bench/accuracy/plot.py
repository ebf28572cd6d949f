#!/usr/bin/python3
"""Plots DIR/accuracy.csv (written by numfrac_accuracy) as relative error against wall time: DIR/accuracy.png.

usage: /usr/bin/python3 bench/accuracy/plot.py DIR
(the same as: PYTHONPATH=python /usr/bin/python3 -m numfrac_plot accuracy DIR, the figure "accuracy" of
python/numfrac_plot, which draws every numfrac figure in one style)
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
from numfrac_plot.__main__ import main  # noqa: E402

if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(["accuracy", sys.argv[1]]))
