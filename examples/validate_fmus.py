"""Validate the three FMUs as an FMI tool would before using them: fmpy's static check of each archive,
and what each one is (interfaces, platforms, variables).

    .venv/bin/python examples/validate_fmus.py [dist]
"""
import pathlib
import sys

from fmpy import read_model_description
from fmpy.validation import validate_fmu

dist = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parent.parent / "dist")
problems = 0
for fmu in sorted(dist.glob("*.fmu")):
    found = validate_fmu(str(fmu))  # the schema and the standard's rules; an empty list is a pass
    md = read_model_description(str(fmu))
    interfaces = [name for name, i in (("CS", md.coSimulation), ("ME", md.modelExchange)) if i]
    print(f"{fmu.name}: FMI {md.fmiVersion} {'+'.join(interfaces)}, {len(md.modelVariables)} variables, "
          f"{'valid' if not found else f'{len(found)} problems'}")
    for problem in found:
        print("   ", problem)
    problems += len(found)
sys.exit(1 if problems else 0)
