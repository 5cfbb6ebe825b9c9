"""Engine capacities and law composition (no Taichi import, so workbench code can use it freely)."""
from __future__ import annotations

from dataclasses import dataclass

from kernels import laws


@dataclass(frozen=True)
class EngineConfig:
    """Capacities and the contact law composition; everything else is runtime data."""

    particles: int = 4096
    pebbles: int | None = None  # default: = particles (all disks)
    primitives: int = 512
    bodies: int = 16
    materials: int = 8
    neighbors: int = 24  # candidate/history slots per pebble (particle contacts)
    wall_neighbors: int = 8  # candidate/history slots per pebble (boundary primitives)
    cells: int = 1 << 20  # neighbour-grid cells (the grid coarsens to fit)
    events: int = 1 << 16  # release-line crossings buffered between two reads
    chunks: int = 64  # deterministic reduction blocks for body loads and wear
    normal: str = "linear"  # contact laws: a name of kernels.laws or a law module's path (see there)
    rolling: str = "none"
    tangential: str = "spring"
    serial: bool = False  # all steps of step(n) in one launch, no thread-pool hand-off per loop (CPU)
    lanes: int = 1  # threads sharing that launch (serial only, CPU only, at most the runtime's threads)
    # Work a scene may not need, compiled out when switched off (the contact forces do not change, bit for bit):
    # clumps=False: every particle is one disk at its centre (no pebble poses, no owner look-ups, no lever
    # arms); load() refuses a scene with a multi-disk clump or an offset disk.
    # peaks=False: no per-particle peak contact force and impact energy (the seed-damage indices read 0).
    clumps: bool = True
    peaks: bool = True
    bonds: bool = False  # parallel bonds (kernels.bonds): their history in the pair lists, their forces

    def __post_init__(self) -> None:
        _ = self.laws  # unknown law names raise kernels.laws.LawError (a ValueError)
        if self.lanes < 1 or (self.lanes > 1 and not self.serial):
            raise ValueError(f"lanes={self.lanes}: lanes are the threads of the single-launch stepper, so "
                             "use lanes >= 1, and lanes > 1 only with serial=True")

    @property
    def laws(self) -> laws.Composition:
        return laws.composition(self.normal, self.tangential, self.rolling)

    @property
    def pebble_capacity(self) -> int:
        return self.pebbles if self.pebbles is not None else self.particles


class CapacityError(RuntimeError):
    """A fixed capacity was exceeded; ``capacity`` names the EngineConfig field to raise."""

    def __init__(self, capacity: str, current: int, message: str):
        super().__init__(message)
        self.capacity = capacity
        self.current = current
