"""Where a cold build's CPU time goes, per table and stage.

Run: ``python benchmarks/build_stages.py [python|c]``.  Imports, then for each built-in
table the CPU time (``time.process_time``) of derivation, CSE and rendering.
"""

from __future__ import annotations

import sys
import time
from itertools import pairwise

started = time.process_time()
from pspb_codegen.compiler.cse import reduce_table  # noqa: E402
from pspb_codegen.compiler.derive import derive_coefficients  # noqa: E402
from pspb_codegen.compiler.driver import resolve_target  # noqa: E402
from pspb_codegen.compiler.render import render_table  # noqa: E402
from pspb_codegen.spec.toml_tables import presets  # noqa: E402


def main(target_name: str) -> None:
    target = resolve_target(target_name)
    print(f"imports: {time.process_time() - started:.2f} s CPU")
    print("| table | derive | cse | render |")
    print("| --- | ---: | ---: | ---: |")
    totals = [0.0, 0.0, 0.0]
    for table in presets():
        marks = [time.process_time()]
        derived = derive_coefficients(table)
        marks.append(time.process_time())
        reduced = reduce_table(derived)
        marks.append(time.process_time())
        render_table(target, reduced)
        marks.append(time.process_time())
        stages = [b - a for a, b in pairwise(marks)]
        totals = [t + s for t, s in zip(totals, stages, strict=True)]
        print(f"| {table.name} | " + " | ".join(f"{s:.3f}" for s in stages) + " |")
    print("| all | " + " | ".join(f"{s:.2f}" for s in totals) + " |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "python")
