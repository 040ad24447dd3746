"""The load phase covers the first run (issue 16 goal 2): no kernel is loaded or compiled later.

numba makes one machine-code version per argument-type signature, on the first call with those
types. A signature the warm-up (``warmup.compile_all``) misses is loaded from the cache — or,
on a fresh clone, compiled — inside the first timed run of a process: that was the slow first
run (0.02 s with a warm cache; seconds of compile that ``run`` printed as a low real-time
factor on a fresh clone). This runs the warm-up in a fresh interpreter, then every built-in
scene, and lists any kernel that gained a signature after the warm-up. No wall time is
asserted.
"""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# Each built-in scene for its first 50 ms (every paper/release scene's approach, contact,
# retract and drive-off; the lab and free-beam scenes' free flight and hover check).
_CHILD = r"""
import gc, json
import micro_osc_sim  # NUMBA_CACHE_DIR before numba is imported
from micro_osc_sim.warmup import compile_all
compile_all(verbose=False)
from numba.core.registry import CPUDispatcher
from micro_osc_sim.scene.load import builtin_names, load_scene
from micro_osc_sim.simulator import Simulator

def signatures():
    return {f"{d.py_func.__module__}.{d.py_func.__qualname__}": [str(s) for s in d.signatures]
            for d in gc.get_objects() if isinstance(d, CPUDispatcher)}

before = signatures()
late = {}
for name in builtin_names():
    scene = load_scene(name)
    sim = Simulator(scene)
    sim.run(min(scene.duration, 0.05))
    for k, sigs in signatures().items():
        new = [s for s in sigs if s not in before.get(k, [])]
        if new:
            late.setdefault(name, {})[k] = new
    before = signatures()
print(json.dumps(late))
"""


def test_warmup_loads_every_kernel_signature_a_run_uses():
    p = subprocess.run([sys.executable, "-c", _CHILD], cwd=ROOT, capture_output=True, text=True,
                       timeout=1800)
    assert p.returncode == 0, p.stderr[-3000:]
    late = json.loads(p.stdout.strip().splitlines()[-1])
    assert late == {}, f"kernel signatures first loaded/compiled inside a run: {late}"
