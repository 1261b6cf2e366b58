"""The one owner of the output columns: what every solver records, and what the writers, the
plots and the measurements read.

A run's outputs on its saved times are the rows of an observation table whose columns are
:data:`COLUMNS`, in this order. Each :class:`Column` says its name (the Solution attribute,
the CSV header, the NetCDF variable), its unit and meaning, its plot label, whether it can be
measured (an :func:`~brake_mol.identify` series), whether it is an energy row
(``sol.energy[name]``), and how the exact inclusion treats it in stick. The kernels write a
row by position through :data:`Col` (a named tuple of ints numba compiles to constants:
``out[Col.PRESSURE] = p``).

Adding an output is one row here plus its line in :func:`brake_mol.solvers.observe.observe_contact`
(or the kernel that knows it); it then appears in ``sol.<name>``, CSV, NetCDF,
:func:`~brake_mol.plotting.plot_solution` (``panels=``) and, if ``measurable``, as a
:class:`~brake_mol.Measurements` series. **Rows are only ever appended**: the positions of the
existing ones are compiled into numba's cached kernels, which do not see this file change.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

__all__ = [
    "Column",
    "COLUMNS",
    "Col",
    "N_COLUMNS",
    "SERIES",
    "ENERGY",
    "WHEEL_SERIES",
    "MEASURABLE",
    "PANELS",
    "VARIABLES",
    "column",
    "TEMPERATURE_UNIT",
]

#: The quantity of the beam temperatures (:data:`brake_mol.solution.units.QUANTITY_UNITS`).
TEMPERATURE_UNIT = "temperature"


@dataclass(frozen=True)
class Column:
    """One output series.

    Attributes
    ----------
    name : str
        Solution attribute (or ``sol.energy`` key), CSV column, NetCDF variable.
    quantity : str
        What it measures (a key of :data:`brake_mol.solution.units.QUANTITY_UNITS`): its
        unit is the scaled one ("1") or, for a physical scene, SI (:mod:`.units`).
    long_name : str
        Its meaning; written to the files.
    label : str
        Plot axis label ("" if not a panel of :func:`~brake_mol.plotting.plot_solution`).
    figure : str
        Where the paper shows it ("" if it does not).
    measurable : bool
        Can be a measured series of :class:`~brake_mol.Measurements` (an identify target).
    energy : bool
        An energy-balance row (SPEC §8): ``sol.energy[name]``, CSV/NetCDF ``energy_<name>``,
        present only when the run carries the energy quadratures.
    driven_only : bool
        An energy row that exists only with a prescribed speed (the drive's work).
    stick_zero : bool
        Exactly 0 in a stick phase of the exact inclusion (no slip: no frictional heating).
    since : int
        The file format (:data:`brake_mol.solution.encoding.FORMAT`) that first wrote it; a file
        of an older format may lack it.
    """

    name: str
    quantity: str
    long_name: str
    label: str = ""
    figure: str = ""
    measurable: bool = False
    energy: bool = False
    driven_only: bool = False
    stick_zero: bool = False
    since: int = 1


#: The observation columns, in the order of a row (append only: see the module docstring).
COLUMNS: tuple[Column, ...] = (
    Column("t", "time", "time"),
    Column(
        "omega",
        "angular_speed",
        "wheel angular speed ω (the prescribed ω_p(t) when driven)",
        "angular speed ω(t)",
        "Fig 4/7 left",
        measurable=True,
    ),
    Column(
        "tip_displacement",
        "length",
        "beam tip displacement u(0, t)",
        "tip displacement u(0,t)",
        "Fig 3/6 left",
        measurable=True,
    ),
    Column(
        "tip_temperature",
        "temperature",
        "beam tip temperature θ(0, t)",
        "tip temperature θ(0,t)",
        "Fig 3/6 right",
        measurable=True,
    ),
    Column(
        "wear",
        "length",
        "tip wear ξ(t), ξ' = k_we p|s| (2.23)",
        "wear ξ(t)",
        "Fig 4/7 right",
        measurable=True,
    ),
    Column(
        "pressure",
        "force",
        "contact force p = (p* + α∫θ dx − δ_w ξ)₊ (2.6; the paper's contact 'pressure' is a "
        "force: N in SI)",
        "contact pressure p(t)",
    ),
    Column(
        "frictional_power",
        "power",
        "frictional power P_f = μ H(p)|s|",
        "frictional power P_f(t)",
        "Fig 5/8",
        measurable=True,
        stick_zero=True,
    ),
    Column("slip", "speed", "slip rate s = hω − u_t(0, t)", "slip rate s = hω − u_t(0)"),
    Column("kinetic", "energy", "beam kinetic energy ½vᵀM_b v", energy=True),
    Column("strain", "energy", "beam strain energy ½c²uᵀK_b u", energy=True),
    Column("viscous_work", "energy", "viscous work ∫ d c² vᵀK_b v dt", energy=True),
    Column("friction_work", "energy", "frictional work ∫ P_f dt", energy=True),
    Column(
        "friction_force",
        "force",
        "friction force on the beam F: μ H(p) sgn s in slip, the stick force σ in stick (2.21)",
        "friction force F(t)",
        measurable=True,
    ),
    Column(
        "drive_work",
        "energy",
        "work of the prescribed drive ∫ h F ω dt",
        energy=True,
        driven_only=True,
    ),
    Column(
        "beam_heat_flux",
        "power",
        "heat flux into the beam at the tip, γ P_f (2.19): k_B θ_x(0, t) = −γ P_f",
        "heat flux into the beam γP_f(t)",
        measurable=True,
        stick_zero=True,
        since=2,
    ),
)

#: Positions of the columns in a row, by upper-case name (``Col.OMEGA == 1``): a named tuple
#: of ints, which numba compiles as constants (an IntEnum would need numba >= 0.59 to index).
Col = namedtuple("Col", [c.name.upper() for c in COLUMNS])(*range(len(COLUMNS)))
N_COLUMNS = len(COLUMNS)
_BY_NAME = {c.name: c for c in COLUMNS}
#: The time series of a Solution (attributes on ``sol.t``), ``t`` first.
SERIES: tuple[str, ...] = tuple(c.name for c in COLUMNS if not c.energy)
#: The energy rows (``sol.energy``).
ENERGY: tuple[str, ...] = tuple(c.name for c in COLUMNS if c.energy)

#: The wheel outputs on ``sol.t`` (Solution properties interpolated from ``sol.wheel``).
WHEEL_SERIES: tuple[Column, ...] = (
    Column(
        "wheel_contact_temperature",
        "wheel_temperature",
        "wheel temperature under the contact patch (patch average, lab frame)",
        "wheel temperature under the patch",
        measurable=True,
    ),
    Column(
        "wheel_max_temperature",
        "wheel_temperature",
        "peak wheel temperature (the bulk temperature for the lumped model)",
        "peak wheel temperature",
    ),
)

#: The series a measurement can hold, with their meanings.
MEASURABLE: dict[str, str] = {c.name: c.long_name for c in COLUMNS + WHEEL_SERIES if c.measurable}
#: The panels :func:`~brake_mol.plotting.plot_solution` draws: name -> (label, figure).
PANELS: dict[str, tuple[str, str]] = {
    c.name: (c.label, c.figure) for c in COLUMNS + WHEEL_SERIES if c.label
}

#: ``quantity`` and ``long_name`` of every variable a Solution file can hold: the columns
#: (energy rows as ``energy_<name>``), then the fields, phases and wheel outputs.
VARIABLES: dict[str, tuple[str, str]] = {
    **{("energy_" if c.energy else "") + c.name: (c.quantity, c.long_name) for c in COLUMNS},
    "x": ("length", "beam node coordinate, tip (x = 0) to clamp (x = 1)"),
    "field_t": ("time", "times of the beam field snapshots"),
    "displacement": ("length", "beam displacement u(x, t)"),
    "temperature": ("temperature", "beam temperature θ(x, t)"),
    "phase_start": ("time", "start of a phase of the exact stick–slip inclusion"),
    "phase_end": ("time", "end of a phase of the exact stick–slip inclusion"),
    "phase_mode": ("none", "friction mode of the phase: slip+, slip- or stick"),
    "wheel_t": ("time", "times of the wheel outputs"),
    **{c.name: (c.quantity, c.long_name) for c in WHEEL_SERIES},
    "wheel_min_temperature": ("wheel_temperature", "lowest wheel temperature"),
    "wheel_heat": ("wheel_heat", "heat stored in the wheel ∫(θ_w − θ_w0) dV"),
    "wheel_heat_in": ("wheel_heat", "heat that entered the wheel by t"),
    "wheel_heat_lost": ("wheel_heat", "heat lost through the Robin surfaces by t"),
    "wheel_angles": ("angle", "wheel rotation angle (lab angle = material angle − it)"),
    "wheel_snapshot_t": ("time", "times of the wheel face snapshots"),
    "wheel_snapshots": (
        "wheel_temperature",
        "wheel temperature on the contact face (material frame)",
    ),
    "wheel_r": ("length", "wheel mesh ring radius"),
    "wheel_phi": ("angle", "wheel mesh sector angle (material frame)"),
    "wheel_x": ("length", "wheel mesh layer position through the thickness (face at 0)"),
}


def column(name: str) -> Column:
    """The column ``name`` (KeyError if there is none)."""
    return _BY_NAME[name]
