"""Prints `<modelIdentifier> <guid>` of each FMU given (fmpy's reading of the file), so the
tests can tell a stale target/fmu/*.fmu from the library they were compiled against.

usage: describe.py X.fmu [Y.fmu ...]
"""

import sys

from fmpy import read_model_description

for path in sys.argv[1:]:
    md = read_model_description(path, validate=False)
    print(md.coSimulation.modelIdentifier, md.guid)
