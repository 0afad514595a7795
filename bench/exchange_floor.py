"""The floor of an exchange with YADE through its Python API: the fastest bulk forms of what the
fluid engine does at each lattice step, timed alone on N spheres (best of 5, the same run).

Run: yade -n -x bench/exchange_floor.py [N]      (default 26700, the paper's grain count)
Times: the pass over O.bodies for the coupled ids and radii; the state read
(Subdomain.getStateValuesFromIds: 13 numbers per body) in one call and in chunks of
yadelbm.engine.EXCHANGE_CHUNK converted one by one; O.forces.setPermF and setPermT mapped over
all bodies at once and in chunks. Writes out/bench/exchange_floor.json.
"""
import gc
import json
import os
import sys

import numpy as np
from yade import O, Subdomain, Sphere, pack

from yadelbm import engine

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_timing, next to this script
from yade_timing import best  # noqa: E402

n = int(sys.argv[1]) if len(sys.argv) > 1 else 26700
if n < 1:
    sys.exit(f"N = {n} is not allowed: a number of spheres >= 1")
sp = pack.SpherePack()
sp.makeCloud((0, 0, 0), (0.11, 0.11, 0.11), rMean=0.0013, rRelFuzz=0.0, num=n, seed=2)
sp.toSimulation()
n = len(O.bodies)
ids = list(range(n))
sd = Subdomain()
forces = O.forces
values = np.full((n, 3), 1e-6)




def scan():
    out, radii = [], []
    for b in O.bodies:
        sh = b.shape
        if isinstance(sh, Sphere) and b.mask:
            out.append(b.id)
            radii.append(sh.radius)


gc.disable()  # as the engine's exchange
rec = {"bodies": n, "chunk": engine.EXCHANGE_CHUNK, "seconds": {
    "scan_ids_and_radii": best(scan),
    "read_state_one_call": best(lambda: np.fromiter(sd.getStateValuesFromIds(ids), float, 13 * n)),
    "read_state_chunked": best(lambda: engine.read_states(sd, ids)),
    "set_force_one_call": best(lambda: list(map(forces.setPermF, ids, values.tolist()))),
    "set_force_chunked": best(lambda: engine.set_each(forces.setPermF, ids, values)),
    "set_torque_chunked": best(lambda: engine.set_each(forces.setPermT, ids, values)),
}}
gc.enable()
s = rec["seconds"]
s["floor"] = s["scan_ids_and_radii"] + s["read_state_chunked"] + s["set_force_chunked"] + s["set_torque_chunked"]
rec["read_one_call_over_chunked"] = s["read_state_one_call"] / s["read_state_chunked"]
rec["set_one_call_over_chunked"] = s["set_force_one_call"] / s["set_force_chunked"]
print(f"exchange floor with {n} spheres (best of 5, per lattice step):")
for k, v in s.items():
    print(f"  {k:22s} {1e3 * v:8.2f} ms")
print(f"  chunks of {engine.EXCHANGE_CHUNK}: read {rec['read_one_call_over_chunked']:.2f} x, "
      f"set {rec['set_one_call_over_chunked']:.2f} x faster than one call")
os.makedirs("out/bench", exist_ok=True)
with open("out/bench/exchange_floor.json", "w") as f:
    json.dump(rec, f, indent=2)
