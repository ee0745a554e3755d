"""CPU seconds per build stage (issue 16): import, model file, derive, content key, generate.

Each model runs in a fresh process (``time.process_time``, this process only; the compile is
``bench_runtime.py``'s).  Run it on two trees alternately to compare them, e.g.

    PYTHONPATH=/work/main python benchmarks/bench_build_stages.py /work/main freight 10 20
    PYTHONPATH=$PWD python benchmarks/bench_build_stages.py $PWD freight 10 20

Models: ``freight`` (examples/freight_18_9996.py) or a pendulum size.  Prints one JSON line per
model with the load average.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

_CHILD = r"""
import json, os, sys, time
root, which = sys.argv[1], sys.argv[2]
t0 = time.process_time()
import lagrange_gen as lg
from lagrange_gen.builder.build import fingerprint
from lagrange_gen.codegen import content_key, generate
t1 = time.process_time()
if which == "freight":
    from lagrange_gen.definition.loader import load_model
    model = load_model(os.path.join(root, "examples", "freight_18_9996.py"))
else:
    sys.path.insert(0, os.path.join(root, "benchmarks"))
    from models import n_link_pendulum
    model = n_link_pendulum(int(which))
t2 = time.process_time()
eom = lg.derive(model)
t3 = time.process_time()
content_key(eom, cse=True, jacobian=True, fingerprint=fingerprint())
t4 = time.process_time()
g = generate(eom)
t5 = time.process_time()
print(json.dumps({"tree": root, "model": which, "import": round(t1 - t0, 3), "model_file": round(t2 - t1, 3),
                  "derive": round(t3 - t2, 3), "key": round(t4 - t3, 3), "generate": round(t5 - t4, 3),
                  "ops_after": g.ops_after, "load": os.getloadavg()[0]}))
"""


def main(argv: list[str]) -> int:
    root, models = argv[0], argv[1:] or ["freight", "10", "20"]
    for which in models:
        subprocess.run([sys.executable, "-c", _CHILD, root, which], check=True, env=dict(os.environ))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
