"""The lattice in slabs of z planes over MPI ranks, from Python (yadelbm built with
-DYADELBM_MPI=ON: ``make mpi`` builds it in build-mpi/python).

Run the same script on every rank (``mpirun -np 4 /usr/bin/python3 script.py``); every method is
collective, called by all ranks in the same order::

    from yadelbm.slab import SlabLattice
    lat = SlabLattice(shape=(64, 64, 128), tau=0.6, collision="trt", precision="float",
                      boundary=("wall", "wall", "pressure"), rho_low=1.001, rho_high=0.999)
    lat.set_particles(pos, radius, vel, omega)   # read on rank 0
    lat.step(10)
    forces = lat.particle_forces()               # (n, 3) on rank 0, empty elsewhere
    state = lat.state()                          # the whole state on rank 0

The arguments are those of yadelbm.Lattice (without skip_interior and in_place); rank r owns
the z planes lat.z_planes. The owned planes' state, and the forces and torques, are bit for bit
those of one Lattice of the whole shape (tests/python_mpi/test_slab.py); with bitwise=False a
slab sweeps fewer planes it does not own and agrees to round-off. Errors are raised on every
rank with the message of the rank that met them.

YADE on rank 0 and the lattice alone on the others: ``LBMEngine(..., slabs=True)`` (or an mpi4py
communicator) in the YADE script of rank 0, and ``serve()`` on the other ranks::

    mpirun -np 1 yade -j4 -n -x script.py : -np 3 /usr/bin/python3 -m yadelbm.slab

The engine's lattice is then a Driver: each of its calls is sent to the serving ranks first.
The run is the one of LBMEngine on one lattice, bit for bit (tests/yade_mpi/test_slab_engine.py).
"""

import atexit

_STOP = "stop"


def SlabLattice(comm=None, bitwise=True, **lattice_arguments):
    """A lattice split over the ranks of `comm` (an mpi4py communicator; default COMM_WORLD)."""
    try:
        from . import _slab
    except ImportError as e:
        raise ImportError("yadelbm.slab needs the module built with -DYADELBM_MPI=ON (make mpi builds it in "
                          f"build-mpi/python; PYTHONPATH=build-mpi/python): {e}") from e
    from mpi4py import MPI
    comm = MPI.COMM_WORLD if comm is None else comm
    return _slab.SlabLattice(comm.py2f(), bool(bitwise), **lattice_arguments)


class Driver:
    """Rank 0's side of a slab lattice whose other ranks run serve(): the calls LBMEngine makes
    of its lattice, each announced to the serving ranks first."""

    def __init__(self, comm=None, bitwise=True, **lattice_arguments):
        from mpi4py import MPI
        from . import _core
        self.comm = MPI.COMM_WORLD if comm is None else comm
        if self.comm.Get_rank() != 0:
            raise _core.ConfigError("yadelbm.slab.Driver runs on rank 0; the other ranks run yadelbm.slab.serve()")
        for k in ("skip_interior", "in_place"):
            if lattice_arguments.pop(k, False):
                raise _core.ConfigError(f"{k} = True is not yet possible with the lattice split over MPI ranks")
        self.comm.bcast(("init", (bool(bitwise), lattice_arguments)), root=0)
        self._lat = SlabLattice(self.comm, bitwise, **lattice_arguments)
        # the radius offset depends on tau, the collision, the weighting and the relaxation only
        small = {k: v for k, v in lattice_arguments.items()
                 if k in ("tau", "collision", "magic", "weighting", "relax_covered_cells", "solid_radius")}
        self._offsets = _core.Lattice(shape=(2, 2, 2), **small)
        self.pushed = False
        self.open = True
        atexit.register(self.close)

    def _call(self, name, payload, *args):
        self.comm.bcast((name, payload), root=0)
        return getattr(self._lat, name)(*args)

    def set_particles(self, pos, radius, vel=None, omega=None):
        return self._call("set_particles", None, pos, radius, vel, omega)

    def step(self, n=1):
        return self._call("step", int(n), int(n))

    def set_solid(self, mask):
        import numpy as np
        m = np.ascontiguousarray(mask, dtype=np.uint8).ravel(order="F")
        return self._call("set_solid", m, m)

    def state(self):
        return self._call("state", None)

    def set_state(self, state, pushed=False):
        from . import _core
        if pushed:
            raise _core.ConfigError("set_state: pushed = True needs in-place streaming, which the slabs do not have")
        return self._call("set_state", None, state)

    def particle_forces(self):
        return self._lat.particle_forces()

    def particle_torques(self):
        return self._lat.particle_torques()

    def hydrodynamic_radius_offset(self, radius):
        return self._offsets.hydrodynamic_radius_offset(radius)

    def timing(self):
        return self._lat.timing()

    def rank_timings(self):
        """Every rank's timing (sweep and exchange seconds, halo bytes), in rank order."""
        self.comm.bcast(("timings", None), root=0)
        return self.comm.gather(self._lat.timing(), root=0)

    def __getattr__(self, name):
        from . import _core
        raise _core.ConfigError(f"{name} is not yet available for a lattice split over MPI ranks (yadelbm.slab)")

    def close(self):
        """Ends serve() on the other ranks (also at exit)."""
        if self.__dict__.get("open"):
            self.open = False
            self.comm.bcast((_STOP, None), root=0)


def serve(comm=None):
    """The loop of the ranks other than 0: the slab lattice calls that rank 0's Driver announces,
    until it closes. An error raised on every rank (ConfigError, InstabilityError) is left to
    rank 0, which reports it; the loop goes on."""
    from mpi4py import MPI
    from . import _core
    comm = MPI.COMM_WORLD if comm is None else comm
    lat = None
    while True:
        name, payload = comm.bcast(None, root=0)
        if name == _STOP:
            return
        try:
            if name == "init":
                bitwise, kw = payload
                lat = SlabLattice(comm, bitwise, **kw)
            elif name == "step":
                lat.step(payload)
            elif name == "set_particles":
                lat.set_particles(None, None)
            elif name == "set_solid":
                lat.set_solid(payload)
            elif name == "state":
                lat.state()
            elif name == "set_state":
                lat.set_state(None)
            elif name == "timings":
                comm.gather(lat.timing(), root=0)
        except (_core.ConfigError, _core.InstabilityError):
            pass


if __name__ == "__main__":
    serve()
