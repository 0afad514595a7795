"""Permeable walls through YADE's interaction masks: the walls normal to the flow keep holding the
coarse grains and let the fines pass.

Two bodies can interact when their masks share a bit (Body.mask & Body.mask != 0):

    body            mask   meets a fine  meets a coarse grain
    fine            0b10        yes           yes
    coarse grain    0b11        yes           yes
    wall            0b11        yes           yes
    permeable wall  0b01        no            yes

This is exact for a size ratio of 10: a real screen with openings between the two sizes would do
the same. Runs inside YADE.

Known limitation: the masks only act when the collider creates a potential interaction. The
contacts between the fines and a wall at the moment it is made permeable are erased
(O.interactions.erase), but YADE keeps each as a potential interaction while the two bounds
overlap, and InteractionLoop, which does not look at the masks, makes it real again at the next
step: those fines stay held by the wall as long as they stay near it. On the tiny 0.1 MPa sample,
119 fines touch the two x walls at the switch; 119 of those contacts are real again one step
later and 111 after 3000 steps (tests/yade/test_scenes.py checks the single-contact case).
make_permeable(..., release_held=True) lets them go (the scene saved and loaded again, so that a
fresh collider filters by the masks); sample.prepare uses it for walls permeable from Table 1's
loading on (doc/design/2026-12-24-permeable-faces.md).

    fines, coarse = walls.split(0.3 * d_coarse)      # body ids by radius
    walls.set_masks(fines, coarse)
    walls.make_permeable(dem.wall_ids(triax), axis=0, fines=fines)
"""
from .. import ConfigError, _runner

MASK_FINE, MASK_COARSE, MASK_WALL, MASK_PERMEABLE = 0b10, 0b11, 0b11, 0b01
AXES = {"x": 0, "y": 1, "z": 2}


def _yade():
    return _runner.yade("yadelbm.scenes.walls")


def split(fine_limit):
    """(fine ids, coarse ids): the spheres with radius < fine_limit (m) and the others."""
    y = _yade()
    fines, coarse = [], []
    for b in y.O.bodies:
        if isinstance(b.shape, y.Sphere):
            (fines if b.shape.radius < fine_limit else coarse).append(b.id)
    return fines, coarse


def set_masks(fines, coarse):
    """Gives the fines MASK_FINE, the coarse grains MASK_COARSE and every non-spherical body
    MASK_WALL."""
    y = _yade()
    fine_set = set(fines)
    coarse_set = set(coarse)
    for b in y.O.bodies:
        if b.id in fine_set:
            b.mask = MASK_FINE
        elif b.id in coarse_set:
            b.mask = MASK_COARSE
        elif not isinstance(b.shape, y.Sphere):
            b.mask = MASK_WALL


def axis_index(axis):
    """0, 1 or 2 for "x", "y", "z" (or the index itself)."""
    k = AXES.get(axis, axis)
    if k not in (0, 1, 2) or isinstance(k, bool):
        raise ConfigError(f"axis = {axis!r} is not allowed: 'x', 'y', 'z' or 0, 1, 2")
    return k


def make_permeable(wall_ids, axis, fines, release_held=False):
    """Makes the walls among wall_ids that are normal to `axis` (boxes of zero extent along it)
    permeable (MASK_PERMEABLE) and erases the existing interactions between them and the fines
    (which YADE makes again while they touch: see the module's known limitation). With
    release_held, those fines are let go too: the scene is saved and loaded again (O.saveTmp,
    O.loadTmp), whose fresh collider makes potential interactions by the masks only, and run one
    DEM step; the engines are then new objects (find them again, dem.find). Returns the ids of the
    walls made permeable."""
    y = _yade()
    O = y.O
    k = axis_index(axis)
    permeable = []
    for i in wall_ids:
        if O.bodies[i].shape.extents[k] == 0:
            O.bodies[i].mask = MASK_PERMEABLE
            permeable.append(i)
    fine_set = set(fines)
    for it in list(O.interactions):
        if (it.id1 in permeable and it.id2 in fine_set) or (it.id2 in permeable and it.id1 in fine_set):
            O.interactions.erase(it.id1, it.id2)
    if release_held and permeable:
        # The erased contacts stay potential interactions of the running collider; a scene saved
        # and loaded again starts its collider afresh, which filters by the masks.
        O.saveTmp("make_permeable")
        O.loadTmp("make_permeable")
        O.run(1, True)
    return permeable


def held_fines(permeable, fines):
    """The number of real interactions between the walls `permeable` and the fines."""
    O = _yade().O
    fine_set, walls_set = set(fines), set(permeable)
    return sum(1 for i in O.interactions if i.isReal and ((i.id1 in walls_set and i.id2 in fine_set)
                                                          or (i.id2 in walls_set and i.id1 in fine_set)))
