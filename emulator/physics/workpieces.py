"""The workpiece library: the seed's three strips and user-defined uniform strips.

Young's moduli are handbook values (steel 200 GPa, aluminium 69 GPa, brass 100 GPa); the
dimensions and masses are the seed's. Damping: the same ratio for every mode, chosen so that a
free decay from 10 % to 2 % of L takes 30 s, as the seed reports (about 0.005 for these strips).
The oscillation is in the horizontal plane: the strip's thickness is along d, its width (the
stiff direction) along a = b x d, which is vertical (gravity along -a).
"""

from __future__ import annotations

from dataclasses import dataclass

from emulator.physics.beam import StripBeam, StripProperties, decay_damping_ratio

SEED_DECAY = (0.10, 0.02, 30.0)  # from, to (fractions of L), seconds


@dataclass(frozen=True)
class Strip:
    """A uniform strip (SI units); ``grip_m`` is the length held in the gripper."""

    name: str
    length_m: float
    width_m: float
    thickness_m: float
    mass_kg: float
    youngs_pa: float
    grip_m: float = 0.03
    modes: int = 6
    elements: int = 24

    @property
    def free_length_m(self) -> float:
        return self.length_m - self.grip_m

    @property
    def bending_stiffness_nm2(self) -> float:
        return self.youngs_pa * self.width_m * self.thickness_m**3 / 12.0

    def properties(self) -> StripProperties:
        return StripProperties(self.free_length_m, self.mass_kg / self.length_m, self.bending_stiffness_nm2)

    def beam(self, damping_ratio: float | None = None) -> StripBeam:
        """The FE beam; damping from the seed's decay time unless given."""
        props = self.properties()
        if damping_ratio is None:
            probe = StripBeam(props, [0.0] * self.modes, self.elements, self.modes)
            damping_ratio = decay_damping_ratio(float(probe.omega_n[0]), *SEED_DECAY)
        return StripBeam(props, [damping_ratio] * self.modes, self.elements, self.modes)


STEEL = Strip("steel", 0.53, 0.018, 0.0005, 0.035, 200e9)
ALUMINIUM = Strip("aluminium", 1.00, 0.015, 0.002, 0.080, 69e9)
BRASS = Strip("brass", 0.73, 0.010, 0.002, 0.118, 100e9)
LIBRARY = {s.name: s for s in (STEEL, ALUMINIUM, BRASS)}
