#!/usr/bin/env python3
"""Writes the bonded pad of scenes/fretting_bonded_pad_2d.toml: a triangular lattice block (spacing 10 um, 61
columns by 24 rows) whose sites are lifted by x^2 / (2 R), R = 51.2 mm, so that its bottom row follows the
cylinder (a lattice's own rows cannot: the sag over the contact is below a row spacing), and the unbent lattice's
bonds (the bent diagonals change length by up to 0.43 x / R, past the proximity rule's cutoff). The bottom row
lies one spacing above the flat's top row (y = 3.98372e-4 m) at the same x, so the pairs meet head to head.
Run from the repository root: python3 scenes/data/fretting_bonded_pad_2d.py"""
import math

spacing, radius, columns, rows = 1.0e-5, 0.0512, 30, 24
row = spacing * math.sqrt(3.0) / 2.0
flat_top = 46 * row  # the flat's top row: floor(0.4 mm / row) rows above its base
bottom = flat_top + spacing + 1.0e-10
sites = []
for j in range(rows):
    for k in range(-columns, columns + 1):
        x = (k + (0.5 if j % 2 else 0.0)) * spacing
        if abs(x) <= columns * spacing + 1e-15:
            sites.append((x, bottom + j * row))
with open("scenes/data/fretting_bonded_pad_2d.csv", "w") as f:
    f.write("# written by scenes/data/fretting_bonded_pad_2d.py\nx,y,radius\n")
    for x, y in sites:
        f.write("%.17g,%.17g,%.17g\n" % (x, y + x * x / (2.0 * radius), 0.5 * spacing))
with open("scenes/data/fretting_bonded_pad_2d.bonds.csv", "w") as f:
    f.write("# written by scenes/data/fretting_bonded_pad_2d.py\ni,j\n")
    for i, (xi, yi) in enumerate(sites):
        for j in range(i + 1, len(sites)):
            xj, yj = sites[j]
            if abs(yj - yi) < 1.5 * row and math.hypot(xj - xi, yj - yi) < 1.01 * spacing:
                f.write("%d,%d\n" % (i, j))
