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
"""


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
