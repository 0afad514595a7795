"""yadelbm.slab.SlabLattice under mpirun against one yadelbm.Lattice on rank 0: moving spheres
across the slab planes, the state, forces and torques bit for bit; a configuration that differs
between ranks refused on every rank. Run: mpirun -np N /usr/bin/python3 tests/python_mpi/test_slab.py
(ctest mpi.python_np2, np3). Exits non-zero on every rank if any check fails."""
import sys

import numpy as np
from mpi4py import MPI

import yadelbm
from yadelbm.slab import SlabLattice

comm = MPI.COMM_WORLD
rank, size = comm.Get_rank(), comm.Get_size()
failures = []


def check(ok, what):
    ok = comm.bcast(bool(ok), root=0)
    if not ok:
        failures.append(what)
    if rank == 0:
        print(("ok   " if ok else "FAIL ") + what, flush=True)


def spheres(step):
    base = np.array([[5.3, 6.1, 10.0, 4.6], [11.2, 3.4, 5.5, 2.5], [2.7, 9.6, 12.0, 1.3], [8.5, 2.2, 14.5, 0.6]])
    vel = np.array([[0.01, 0.0, 0.03], [-0.02, 0.01, 0.04], [0.0, -0.01, -0.05], [0.03, 0.0, -0.04]])
    omega = np.tile([0.002, -0.003, 0.004], (4, 1))
    return base[:, :3] + step * vel, base[:, 3], vel, omega


args = dict(shape=(16, 12, 22), tau=0.6, collision="trt", boundary=("periodic", "periodic", "wall"),
            body_force=(2e-5, 0.0, -1e-5))
for precision in ("float", "double"):
    kw = dict(args, precision=precision)
    lat = SlabLattice(**kw)
    one = yadelbm.Lattice(**kw) if rank == 0 else None
    same = True
    for step in range(15):
        pos, radius, vel, omega = spheres(step)
        lat.set_particles(pos, radius, vel, omega)
        lat.step(1)
        if rank == 0:
            one.set_particles(pos, radius, vel, omega)
            one.step(1)
            same = same and np.array_equal(lat.particle_forces(), one.particle_forces()) \
                and np.array_equal(lat.particle_torques(), one.particle_torques())
    state = lat.state()
    if rank == 0:
        same = same and np.array_equal(state, one.state().ravel()) and np.abs(one.particle_forces()).sum() > 0
    check(same, f"{precision}: {size} ranks, forces, torques and state bit for bit over 15 steps")
    t = lat.timing()
    check(t["steps"] == 15 and (size == 1 or t["bytes_per_step"] > 0), f"{precision}: timing {t}")

# a configuration that differs between ranks: refused on every rank, naming the field
try:
    SlabLattice(**dict(args, tau=0.6 if rank == 0 else 0.7))
    msg = ""
except yadelbm.ConfigError as e:
    msg = str(e)
if size > 1:
    check(comm.allreduce(int("tau = 0.7 here" in msg), op=MPI.MIN) == 1, "differing tau refused on every rank")

bad = comm.allreduce(len(failures), op=MPI.MAX)
sys.exit(1 if bad else 0)
