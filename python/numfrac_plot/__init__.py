"""numfrac's figures, drawn with matplotlib in one publication style.

Run ``python3 -m numfrac_plot FIGURE DIR [options]`` with the folder holding this package on PYTHONPATH
(``python3 -m numfrac_plot --help`` lists the figures). Each figure reads the CSV files numfrac writes in
DIR and writes one PNG, complete or absent (drawn under a temporary name, then renamed). numfrac's
commands and the bench/ scripts call it the same way.

Adding a figure: in a module of this package, write one function ``def name(directory, out=None, ...)``
decorated with ``@core.figure("name", "what it shows", options...)``, and list the module in
``FIGURE_MODULES`` below.

This file imports nothing, so that ``python3 -m numfrac_plot`` can say clearly when matplotlib is missing.
"""

FIGURE_MODULES = ("fragments", "accuracy", "calving", "fretting")
