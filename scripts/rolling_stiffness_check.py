"""Why scripts/suffusion.py sets YADE's rolling stiffness itself (doc/suffusion.md, stage 1).

    yade -n -x scripts/rolling_stiffness_check.py [SAMPLE.yade.gz]

Loads a prepared sample (default: the quick 0.1 MPa sample that `make demo` saves), and for the
contacts of fines reports kr / (ks r_f^2) with the script's krot and with krot = 1 (an absolute
1 N m/rad, for comparison), and the DEM step over the fines' critical step for both; then runs 5 ms with local damping 0.2 at the
sample's DEM step and at a 5x smaller one and prints the largest surface speed omega r of a fine.
"""
import math
import sys

from yade import O, Sphere, NewtonIntegrator, InteractionLoop

path = sys.argv[1] if len(sys.argv) > 1 else "out/suffusion/samples/sample4_quick_sv100kPa_eta0.70_seed1.yade.gz"


def ratios():
    r_max = max(b.shape.radius for b in O.bodies if isinstance(b.shape, Sphere))
    out = []
    for i in O.interactions:
        b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
        if not (i.isReal and isinstance(b1.shape, Sphere) and isinstance(b2.shape, Sphere)):
            continue
        rf = min(b1.shape.radius, b2.shape.radius)
        if rf < 0.3 * r_max and i.phys.ks > 0:  # a contact of a fine
            out.append(i.phys.kr / (i.phys.ks * rf * rf))
    out.sort()
    return out


def max_spin(dt_factor, krot):
    O.load(path)
    ip2 = [e for e in O.engines if isinstance(e, InteractionLoop)][0].physDispatcher.functors[0]
    if krot is not None:
        ip2.krot = krot
        for i in O.interactions:
            if i.isReal:
                i.phys.kr = krot
    for e in O.engines:
        if isinstance(e, NewtonIntegrator):
            e.damping = 0.2
    O.dt = O.dt * dt_factor
    r_max = max(b.shape.radius for b in O.bodies if isinstance(b.shape, Sphere))
    fines = [b.id for b in O.bodies if isinstance(b.shape, Sphere) and b.shape.radius < 0.3 * r_max]
    O.run(int(0.005 / O.dt), True)
    return max(O.bodies[i].state.angVel.norm() * O.bodies[i].shape.radius for i in fines
               if O.bodies[i] is not None)


def step_margin(krot):
    """O.dt over the critical step 2 / omega_max of the stiffest fine, with omega_max from the
    rotational (ks r^2 + kr per contact over the inertia 0.4 m r^2) and normal (kn / m) sums."""
    r_max = max(b.shape.radius for b in O.bodies if isinstance(b.shape, Sphere))
    worst = 0.0
    for b in O.bodies:
        if not isinstance(b.shape, Sphere) or b.shape.radius >= 0.3 * r_max:
            continue
        r, m = b.shape.radius, b.state.mass
        real = [i for i in O.interactions.withBody(b.id) if i.isReal]
        rot = sum(i.phys.ks * r * r + (i.phys.kr if krot is None else krot) for i in real)
        worst = max(worst, math.sqrt(rot / (0.4 * m * r * r)), math.sqrt(sum(i.phys.kn for i in real) / m))
    return O.dt * worst / 2


O.load(path)
ip2 = [e for e in O.engines if isinstance(e, InteractionLoop)][0].physDispatcher.functors[0]
r = ratios()
r_max = max(b.shape.radius for b in O.bodies if isinstance(b.shape, Sphere))
ks_r2 = sorted(i.phys.ks * min(O.bodies[i.id1].shape.radius, O.bodies[i.id2].shape.radius) ** 2
               for i in O.interactions if i.isReal and isinstance(O.bodies[i.id1].shape, Sphere)
               and isinstance(O.bodies[i.id2].shape, Sphere)
               and min(O.bodies[i.id1].shape.radius, O.bodies[i.id2].shape.radius) < 0.3 * r_max and i.phys.ks > 0)
print(f"sample {path}: krot = {ip2.krot:.3g} N m/rad; kr / (ks r_f^2) of {len(r)} fine contacts: "
      f"median {r[len(r) // 2]:.3g} (with krot = 1: median {1.0 / ks_r2[len(ks_r2) // 2]:.3g})")
print(f"DEM step over the fines' critical step: {step_margin(None):.3g} with the script's krot, "
      f"{step_margin(1.0):.3g} with krot = 1")
for krot in (None, 1.0):
    name = f"krot = {ip2.krot:.3g} (script)" if krot is None else "krot = 1 (YADE's absolute stiffness)"
    for f in (1.0, 0.2):
        print(f"{name}, DEM step x {f}: largest omega r of a fine after 5 ms: {max_spin(f, krot):.3g} m/s",
              flush=True)
