"""What LBMEngine's check of the scene's bodies costs (engine._coupled_bodies): YADE's sums over
the bodies it could use, each timed alone on a saved scene, best of 7.

Run: yade -j2 -n -x bench/signature_cost.py FILE.yade.gz
(e.g. out/suffusion/samples/sample4_paper_sv100kPa_eta0.70_seed1.yade.gz, which bench/coupled_step.py
prepares). Prints ms per call; the engine uses len(O.bodies) and utils.getSpheresVolume2D.
"""
import os
import sys

from yade import O, utils

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))  # yade_timing, next to this script
from yade_timing import best  # noqa: E402

if len(sys.argv) < 2:
    sys.exit("give the saved scene: yade -n -x bench/signature_cost.py FILE.yade.gz")
O.load(sys.argv[1])


print(f"{len(O.bodies)} bodies, {O.interactions.countReal()} contacts")
for name, f in (("len(O.bodies)", lambda: len(O.bodies)),
                ("utils.getSpheresVolume(mask=-1)", lambda: utils.getSpheresVolume(mask=-1)),
                ("utils.getSpheresMass(mask=-1)", lambda: utils.getSpheresMass(mask=-1)),
                ("utils.getSpheresVolume2D(mask=-1)", lambda: utils.getSpheresVolume2D(mask=-1))):
    print(f"  {name:36s} {1e3 * best(f, 7):8.2f} ms")
