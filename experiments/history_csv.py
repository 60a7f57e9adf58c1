"""Reads a history.csv of `lpesim run` (one column per quantity, named with its unit) into a
dict of column name -> list of floats; the plotting scripts next to it share it."""
import csv
import sys


def read(path, who):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{who}: {path} has no rows")
    return {k: [float(r[k]) for r in rows] for k in rows[0]}
