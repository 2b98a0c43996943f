"""Display units: the model runs in lbf and in (as the paper); the explorer shows US or SI."""

from __future__ import annotations

from dataclasses import dataclass

LBF_N = 4.4482216152605  # N per lbf
IN_MM = 25.4  # mm per in


@dataclass(frozen=True)
class Units:
    """Factors from the model's units (in, lbf) to the shown ones, and their names."""

    name: str
    length: str  # positions, radii, the notch
    length_f: float  # shown per in
    w: str  # displacements in the plots and the status
    w_f: float  # shown per in
    force: str
    force_f: float  # shown per lbf
    energy: str
    energy_f: float  # shown per lbf*in
    stress: str
    stress_f: float  # shown per psi
    stiffness: str
    stiffness_f: float  # shown per lbf/in

    def L(self, x_in: float, digits: int = 4) -> str:
        return f"{x_in * self.length_f:.{digits}g} {self.length}"

    def W(self, w_in: float, digits: int = 4) -> str:
        return f"{w_in * self.w_f:.{digits}g} {self.w}"

    def F(self, p_lbf: float, digits: int = 4) -> str:
        return f"{p_lbf * self.force_f:.{digits}g} {self.force}"


US = Units(
    name="US",
    length="in",
    length_f=1.0,
    w="×10⁻³ in",
    w_f=1e3,
    force="lbf",
    force_f=1.0,
    energy="10⁻³ lbf·in",
    energy_f=1e3,
    stress="psi",
    stress_f=1.0,
    stiffness="lbf/in",
    stiffness_f=1.0,
)
SI = Units(
    name="SI",
    length="mm",
    length_f=IN_MM,
    w="µm",
    w_f=IN_MM * 1e3,
    force="N",
    force_f=LBF_N,
    energy="N·mm",
    energy_f=LBF_N * IN_MM,
    stress="MPa",
    stress_f=LBF_N / IN_MM**2,
    stiffness="N/mm",
    stiffness_f=LBF_N / IN_MM,
)
UNITS = {"US": US, "SI": SI}
