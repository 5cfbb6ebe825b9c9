"""Device state of the engine: one field per quantity, allocated once by capacity.

Everything a kernel reads (counts, geometry, poses, material tables, dt) lives in these fields as data,
so a new scene of the same capacity re-uploads arrays and never recompiles.
"""
from __future__ import annotations

import taichi as ti

from kernels import wall_search
from kernels.columns import CONTACT_OUT, LOAD, MOTION
from kernels.bonds import HISTORY as BOND_HISTORY
from kernels.config import CapacityError, EngineConfig  # noqa: F401  (re-exported)


# word indices into the barrier field of the lanes stepper (lanes._step_lanes), 16 words (64 bytes) apart
# where different lanes write them: the spin limit, the patience and the allowance per step (read-only while
# stepping); generation, abort flag and stop request; arrival count; each lane's polls at the barriers
BAR_LIMIT, BAR_PATIENCE, BAR_ALLOWANCE = 1, 2, 3
BAR_GEN, BAR_ABORT, BAR_STOP = 16, 17, 18
BAR_COUNT = 32
BAR_SPUN, MAX_LANES = 48, 256  # lane l's polls in word BAR_SPUN + 16 l (lanes past MAX_LANES share the last)
BARRIER_WORDS = BAR_SPUN + 16 * MAX_LANES




def slot_records(pebbles: int, slots: int, layout, buffers: int = 0) -> dict[str, object]:
    """Per-(pebble, slot) fields, indexed [q, s] (or [buffer, q, s]) but stored slot-major: the pebble index
    runs fastest in memory, so a pass over the pebbles reads slot s of neighbouring pebbles from one cache
    line, and the unused tail slots of the fixed capacity are never touched (pebble-major storage would move
    every slot of the capacity through the cache, and the step is memory-bound). The fields of ``layout``
    (see ``records``) are
    interleaved per (pebble, slot): a contact's partner and history are one stream, not one per field."""
    made = {name: _field(dtype, size) for name, dtype, size in layout}
    if buffers:
        node = ti.root.dense(ti.i, buffers).dense(ti.k, slots).dense(ti.j, pebbles)
    else:
        node = ti.root.dense(ti.j, slots).dense(ti.i, pebbles)
    node.place(*made.values())
    return made


def slot_field(dtype, pebbles: int, slots: int, buffers: int = 0, vector: int = 0):
    """One per-(pebble, slot) field (``slot_records``)."""
    return slot_records(pebbles, slots, (("field", dtype, vector),), buffers)["field"]


# Records (name, dtype, vector size or 0 for a scalar): fields stored interleaved, one record per index.
# Once a step's working set outgrows the caches, one field per quantity makes each loop stream a dozen
# arrays at once, and each partner of a contact costs seven cache lines (position, velocity, spin, mass,
# inertia, material, radius) where a record costs one or two.
CONTACT_RECORD = (("x", float, 2), ("vp", float, 2), ("wp", float, 0), ("mass", float, 0),
                  ("inertia", float, 0), ("mat", ti.i32, 0), ("alive", ti.i32, 0))
KICK_RECORD = (("v", float, 2), ("force", float, 2), ("w", float, 0), ("theta", float, 0), ("torque", float, 0),
               ("inv_mass", float, 0), ("inv_inertia", float, 0))
PEBBLE_RECORD = (("ppos", float, 2), ("pvel", float, 2), ("prad", float, 0), ("owner", ti.i32, 0))


def _field(dtype, size: int, shape=None):
    return ti.Vector.field(size, dtype, shape=shape) if size else ti.field(dtype, shape=shape)


def records(count: int, layout) -> dict[str, object]:
    """The fields of ``layout`` stored as ``count`` records (array of structures): one Taichi dense node
    holding them all, so record i's members are adjacent in memory. Kernels index them as separate fields."""
    made = {name: _field(dtype, size) for name, dtype, size in layout}
    ti.root.dense(ti.i, count).place(*made.values())
    return made


def allocate(cfg: EngineConfig) -> dict[str, object]:
    """All device fields, by name."""
    n, p, k, b, m = cfg.particles, cfg.pebble_capacity, cfg.primitives, cfg.bodies, cfg.materials
    nl, wl, c = cfg.neighbors, cfg.wall_neighbors, cfg.chunks
    f: dict[str, object] = {}

    def scalar(name: str, dtype=float) -> None:
        f[name] = ti.field(dtype, shape=())

    for name in ("n_particles", "n_pebbles", "n_primitives", "n_bodies", "n_cells", "grid_nx", "grid_ny",
                 "current", "rebuild", "overflow_neighbors", "overflow_walls", "n_events", "removed",
                 "n_rebuilds", "has_release", "chunk_size", "n_chunks", "n_wall_ids"):
        scalar(name, ti.i32)
    for name in ("grid_h", "skin", "travel", "travel_rate", "wear_coefficient"):
        scalar(name)
    # the lanes stepper's barrier words, 64 bytes away from any other field, so lanes polling it never
    # steal the cache line of a scalar that the working lanes read
    f["barrier"] = ti.field(ti.i32, shape=BARRIER_WORDS)
    f["grid_origin"] = ti.Vector.field(2, float, shape=())
    f["gravity"] = ti.Vector.field(2, float, shape=())
    f["domain"] = ti.Vector.field(4, float, shape=())
    f["release"] = ti.Vector.field(3, float, shape=())

    # particles (rigid clumps), stored as records of the fields that the same loops read together
    # (``records``): what a contact reads of its partner, and what the kicks read and write
    f.update(records(n, CONTACT_RECORD))
    f.update(records(n, KICK_RECORD))
    for name in ("peak_force", "peak_energy"):
        f[name] = ti.field(float, shape=n)
    for name in ("released", "first_pebble", "n_pebble"):
        f[name] = ti.field(ti.i32, shape=n)

    # pebbles: a clump's pose, velocity, radius and owner as one record; a disk engine reads its particle's
    # record for the pose and velocity (ForcesMixin._pos), so there its radius stands alone
    if cfg.clumps:
        f.update(records(p, PEBBLE_RECORD))
    else:
        for name, dtype, size in PEBBLE_RECORD:
            f[name] = _field(dtype, size, p)
    for name in ("offset", "pbuild"):
        f[name] = ti.Vector.field(2, float, shape=p)
    for name in ("cell_of", "sorted_ids"):
        f[name] = ti.field(ti.i32, shape=p)

    # half neighbour lists (partners with a higher id only) with the pair's contact history, double-buffered
    # (index `current`); the lower-id pebble owns the pair and computes it once per step
    # (with the contact history: see below)
    f["ncount"] = ti.field(ti.i32, shape=(2, p))
    # reverse lists of the current half lists: slots (a * nl + s) of lower-id partners a, sorted by a
    f["rlist"] = slot_field(ti.i32, p, nl)
    f["rcount"] = ti.field(ti.i32, shape=p)
    # this step's result of each owned pair contact, gathered by both pebbles in a fixed order
    # (F_x, F_y on the owner a (b gets the opposite), torque on a, torque on b, |F_n| for the peak contact
    # force, impact energy of a contact that began this step): one slot's six values in one cache line, so
    # the gather reads one line per contact where five fields made it read five
    # (without peaks, EngineConfig.peaks=False, the first four only)
    f["c_out"] = slot_field(float, p, nl, vector=len(CONTACT_OUT) if cfg.peaks else CONTACT_OUT.fn)
    # this step's sum of each pebble's pair contacts, accumulated in the pair phase (F_x, F_y, torque, peak
    # |F_n|, peak impact energy) for the pebbles whose owners all run in the same lane, and which way the
    # gather reads each pebble (1: this sum, 0: the lists). Not state: the sums are cleared as the gather
    # reads them, the modes are set at each rebuild and cleared by load_state (without peaks: the first three)
    f.update(records(p, (("p_acc", float, len(LOAD) if cfg.peaks else LOAD.fn), ("pmode", ti.i32, 0))))
    # this step's sum of each pebble's wall contacts (F_x, F_y, torque, peak |F_n|, peak impact energy)
    f["w_out"] = ti.Vector.field(len(LOAD), float, shape=p)
    # the pebbles with wall candidates in the current wall lists, in increasing id (set at each rebuild),
    # and where each load chunk's pebbles start among them: the wall and body-load loops visit these only
    f["wall_ids"] = ti.field(ti.i32, shape=p)
    f["chunk_first"] = ti.field(ti.i32, shape=c + 1)
    for name in ("wblock_sum", "wblock_start"):  # prefix-sum blocks of 256 pebbles (stepper.SCAN_BLOCK)
        f[name] = ti.field(ti.i32, shape=p // 256 + 1)
    f["wcount"] = ti.field(ti.i32, shape=(2, p))
    # particle-contact and wall-contact lists with their history, one record per (buffer, pebble, slot):
    # partner, touching flag, and the values the contact laws keep (``history_fields``)
    for prefix, partner, slots in (("h", "nlist", nl), ("hw", "wlist", wl)):
        layout = [(partner, ti.i32, 0), (f"{prefix}_on", ti.i32, 0)]
        layout += [(name, float, 0) for name in history_fields(cfg, prefix)]
        f.update(slot_records(p, slots, layout, buffers=2))
    # this step's wall-contact loads per slot (for the deterministic body/primitive reductions)
    f["wl_force"] = slot_field(float, p, wl, vector=2)
    f["wl_torque"] = slot_field(float, p, wl)
    f["wl_power"] = slot_field(float, p, wl)
    f["wl_wear"] = slot_field(float, p, wl)
    f["wl_impact"] = slot_field(float, p, wl)

    # grid
    f["cell_count"] = ti.field(ti.i32, shape=cfg.cells)
    f["cell_start"] = ti.field(ti.i32, shape=cfg.cells)
    f["cell_fill"] = ti.field(ti.i32, shape=cfg.cells)
    for name in ("block_sum", "block_start"):  # prefix-sum blocks of 256 cells (stepper.SCAN_BLOCK)
        f[name] = ti.field(ti.i32, shape=cfg.cells // 256 + 1)

    # boundaries and bodies
    f["pkind"] = ti.field(ti.i32, shape=k)
    f["pbody"] = ti.field(ti.i32, shape=k)
    f["pdata"] = ti.Vector.field(5, float, shape=k)
    f["padj"] = ti.Vector.field(2, ti.i32, shape=k)
    f["motion"] = ti.Vector.field(len(MOTION), float, shape=b)
    f["bmat"] = ti.field(ti.i32, shape=b)
    f["bcenter"] = ti.Vector.field(2, float, shape=b)  # current rotation centre (world)
    f["bvel"] = ti.Vector.field(2, float, shape=b)
    f["bcos"] = ti.field(float, shape=b)  # cos and sin of its angle, once per step rather than per wall contact
    f["bsin"] = ti.field(float, shape=b)
    f["bomega"] = ti.field(float, shape=b)
    f.update(wall_search.allocate(cfg))  # per-body grids of the primitives (wall candidates at a rebuild)

    # cumulative loads, per reduction chunk (summed in fixed order on the host)
    f["acc_impulse"] = ti.Vector.field(2, float, shape=(c, b))
    f["acc_angular_impulse"] = ti.field(float, shape=(c, b))
    f["acc_work"] = ti.field(float, shape=(c, b))
    f["acc_wear"] = ti.field(float, shape=(c, k))
    f["acc_impact"] = ti.field(float, shape=(c, k))

    # materials
    f["pair"] = ti.field(float, shape=(m, m, len(cfg.laws.columns)))

    # release-line events
    f["ev_step"] = ti.field(ti.i32, shape=cfg.events)
    f["ev_id"] = ti.field(ti.i32, shape=cfg.events)
    f["ev_pos"] = ti.Vector.field(2, float, shape=cfg.events)
    f["ev_vel"] = ti.Vector.field(2, float, shape=cfg.events)
    if cfg.bonds:  # kernels.bonds: parameters, counts by cause (and made), break events
        f.update(bonds_fields(cfg))
    return f


def bonds_fields(cfg: EngineConfig) -> dict[str, object]:
    """The fields of the parallel bonds (kernels.bonds): k_n, k_s, lambda, thickness; breaks by cause and
    bonds made; the step under way (for the rebuild's events); the break events since the host read them."""
    return {"bond_param": ti.Vector.field(4, float, shape=()), "bond_counts": ti.field(ti.i32, shape=4),
            "n_bond_events": ti.field(ti.i32, shape=()), "bond_now": ti.field(ti.i32, shape=()),
            "bev_step": ti.field(ti.i32, shape=cfg.events), "bev_cause": ti.field(ti.i32, shape=cfg.events),
            "bev_ids": ti.Vector.field(2, ti.i32, shape=cfg.events),
            "bev_pos": ti.Vector.field(2, float, shape=cfg.events)}


# The engine's state in named groups (Engine.particles, .pebble, ...): kernels read a field as
# ``self.particles.x[i]``. Each group lists its members; the contact laws' history fields (``h_<name>``,
# ``hw_<name>``) join the contacts.
GROUPS = {
    "particles": ("n_particles", "x", "vp", "wp", "mass", "inertia", "mat", "alive", "v", "force", "w", "theta",
                  "torque", "inv_mass", "inv_inertia", "peak_force", "peak_energy", "released", "first_pebble",
                  "n_pebble", "gravity"),
    "pebble": ("n_pebbles", "ppos", "pvel", "prad", "owner", "offset", "pbuild", "cell_of", "sorted_ids"),
    # neighbour lists with their history, the per-step results and sums, and the list rebuild's state
    "contacts": ("current", "rebuild", "n_rebuilds", "skin", "overflow_neighbors", "overflow_walls", "pair",
                 "nlist", "ncount", "rlist", "rcount", "h_on", "c_out", "p_acc", "pmode", "wlist", "wcount",
                 "hw_on", "w_out", "wall_ids", "n_wall_ids", "chunk_first", "wblock_sum", "wblock_start",
                 "wl_force", "wl_torque", "wl_power", "wl_wear", "wl_impact"),
    # boundary primitives, the bodies that carry them and their motion, and the domain
    "bounds": ("n_primitives", "n_bodies", "pkind", "pbody", "pdata", "padj", "motion", "bmat", "bcenter", "bvel",
               "bcos", "bsin", "bomega", "travel", "travel_rate", "domain",
               "wg_origin", "wg_h", "wg_dims", "wg_start", "wg_count", "wg_ids", "wall_search_all"),
    "grid": ("n_cells", "grid_nx", "grid_ny", "grid_h", "grid_origin", "cell_count", "cell_start", "cell_fill",
             "block_sum", "block_start"),
    # what a run reads out: body loads and wear per reduction chunk, release-line events, removals
    "sensors": ("chunk_size", "n_chunks", "acc_impulse", "acc_angular_impulse", "acc_work", "acc_wear", "acc_impact",
              "wear_coefficient", "release", "has_release", "n_events", "ev_step", "ev_id", "ev_pos", "ev_vel",
              "removed"),
    "lanes": ("barrier",),  # the lanes stepper's barrier words
    # the parallel bonds' parameters, counts and break events (kernels.bonds; their history is the contacts')
    "bonding": ("bond_param", "bond_counts", "n_bond_events", "bond_now", "bev_step", "bev_cause", "bev_ids",
                "bev_pos"),
}


class FieldGroup:
    """A named group of device fields; its members are attributes (``group.x``)."""

    def __init__(self, name: str, members: dict[str, object]):
        self.name = name
        self.members = tuple(members)
        for key, value in members.items():
            setattr(self, key, value)

    def __repr__(self) -> str:
        return f"FieldGroup({self.name}: {', '.join(self.members)})"


def group_fields(fields: dict[str, object]) -> dict[str, FieldGroup]:
    """The fields of ``allocate`` in their ``GROUPS``; every field is in exactly one group."""
    placed = {name: group for group, names in GROUPS.items() for name in names}
    members: dict[str, dict[str, object]] = {group: {} for group in GROUPS}
    for name, value in fields.items():
        group = placed.get(name) or ("contacts" if name.startswith(("h_", "hw_")) else None)
        if group is None:
            raise KeyError(f"field {name} belongs to no group of kernels.fields.GROUPS")
        members[group][name] = value
    return {group: FieldGroup(group, m) for group, m in members.items()}


def history_fields(cfg: EngineConfig, prefix: str) -> tuple[str, ...]:
    """The fields of the values the contact laws keep per contact: ``h_<name>`` for the particle lists,
    ``hw_<name>`` for the wall lists (``prefix``), in ``Composition.history`` order; the particle lists of
    an engine with bonds keep the bond's values after them (``kernels.bonds.HISTORY``)."""
    names = cfg.laws.history + (BOND_HISTORY if cfg.bonds and prefix == "h" else ())
    return tuple(f"{prefix}_{name}" for name in names)


# fields that make up the dynamic state (checkpoint = these, bit for bit), with the laws' history
STATE_FIELDS = (
    "x", "v", "vp", "force", "theta", "w", "wp", "torque", "peak_force", "peak_energy", "alive", "released",
    "pbuild", "ppos", "pvel", "nlist", "ncount", "rlist", "rcount", "wlist", "wcount", "h_on", "hw_on",
    "acc_impulse", "acc_angular_impulse", "acc_work",
    "acc_wear", "acc_impact", "current", "rebuild", "travel", "removed", "n_rebuilds",
)


def state_fields(cfg: EngineConfig) -> tuple[str, ...]:
    """The state fields of an engine built with ``cfg``: a disk engine's pebble poses are its particles'
    (ForcesMixin._pos), so ppos and pvel are not its state."""
    names = (STATE_FIELDS + history_fields(cfg, "h") + history_fields(cfg, "hw")
             + (("bond_counts",) if cfg.bonds else ()))
    return tuple(name for name in names if cfg.clumps or name not in ("ppos", "pvel"))
