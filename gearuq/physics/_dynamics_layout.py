"""Array layouts shared by the RK4 integrators of :mod:`gearuq.physics.dynamics`, each entry by name.

The numba kernel (:mod:`._dynamics_kernel`), its numpy mirror (:mod:`._dynamics_numpy`) and the
scalar code both use (:mod:`._dynamics_scalar`, :mod:`._dynamics_events`) address every array below through these
constants, never by a bare number: renaming an entry fails at import, reordering one moves both
kernels together. ``tests/physics/test_dynamics_layout.py`` checks that the indices are distinct,
cover each layout and that both kernels fill every statistic.
"""

from __future__ import annotations

#: Continuous-time statistics accumulated over the record window (column of the ``stats`` array).
STATS: tuple[str, ...] = (
    "deflection_abs_max",  # max |delta| (cubic Hermite on each piece, both sides of every jump and switch)
    "deflection_max",
    "deflection_min",
    "deflection_integral",  # int delta dt (trapezoid with end-derivative correction: exact for cubics)
    "deflection_square_integral",  # int delta^2 dt
    "deflection_cube_integral",
    "deflection_fourth_integral",
    "negative_time",  # time with delta < 0 (roots of the cubic Hermite of each piece)
    "back_contact_time",  # time in back-flank contact (contact loss only)
    "contact_switches",  # switches of the force law (contact loss only; count)
    "force_max",  # extrema of the piecewise force, taken piece by piece
    "force_min",
    "force_integral",
    "force_square_integral",
    "pinion_abs_max",  # max |y1|
    "pinion_square_integral",
    "pinion_x_square_integral",
    "transmission_error_max",  # p = r_b1 theta1 - r_b2 theta2
    "transmission_error_min",
)
N_STATS = len(STATS)
#: The statistics by what they describe; the kernel accumulates a group only when an output needs it (the
#: deflection's always: the study layer's status reads the time in tension), the others are NaN.
STATISTIC_GROUPS: dict[str, tuple[str, ...]] = {
    "deflection": STATS[:STATS.index("force_max")],
    "force": ("force_max", "force_min", "force_integral", "force_square_integral"),
    "motion": ("pinion_abs_max", "pinion_square_integral", "transmission_error_max", "transmission_error_min"),
    "lateral": ("pinion_x_square_integral",),  # needs the DOFs off the line of action integrated
}
DEFLECTION_ABS_MAX = STATS.index("deflection_abs_max")
DEFLECTION_MAX = STATS.index("deflection_max")
DEFLECTION_MIN = STATS.index("deflection_min")
DEFLECTION_INTEGRAL = STATS.index("deflection_integral")
DEFLECTION_SQUARE_INTEGRAL = STATS.index("deflection_square_integral")
DEFLECTION_CUBE_INTEGRAL = STATS.index("deflection_cube_integral")
DEFLECTION_FOURTH_INTEGRAL = STATS.index("deflection_fourth_integral")
NEGATIVE_TIME = STATS.index("negative_time")
BACK_CONTACT_TIME = STATS.index("back_contact_time")
CONTACT_SWITCHES = STATS.index("contact_switches")
FORCE_MAX = STATS.index("force_max")
FORCE_MIN = STATS.index("force_min")
FORCE_INTEGRAL = STATS.index("force_integral")
FORCE_SQUARE_INTEGRAL = STATS.index("force_square_integral")
PINION_ABS_MAX = STATS.index("pinion_abs_max")
PINION_SQUARE_INTEGRAL = STATS.index("pinion_square_integral")
PINION_X_SQUARE_INTEGRAL = STATS.index("pinion_x_square_integral")
TRANSMISSION_ERROR_MAX = STATS.index("transmission_error_max")
TRANSMISSION_ERROR_MIN = STATS.index("transmission_error_min")
#: statistics that start at -inf (running maxima) and at +inf (running minima); the rest start at 0
STATS_MAXIMA = (DEFLECTION_MAX, FORCE_MAX, TRANSMISSION_ERROR_MAX)
STATS_MINIMA = (DEFLECTION_MIN, FORCE_MIN, TRANSMISSION_ERROR_MIN)

#: Fields of the per-sample tables at the stage nodes (last axis of the ``tables`` array); the names
#: are those of :class:`gearuq.physics.dynamics.DynamicTables`.
TABLE_FIELDS: tuple[str, ...] = (
    "stiffness",
    "stiffness_rate",
    "damping",
    "damping_rate",
    "error",  # e_s + e_w (the long-period error is computed from exact sines)
    "error_rate",
    "error_acceleration",
    "friction_share",
    "wear_error",  # e_w alone: the back flank is not worn, so its clearance is backlash + e_w
    "wear_error_rate",
    "wear_error_acceleration",
)
N_TABLE_FIELDS = len(TABLE_FIELDS)
STIFFNESS = TABLE_FIELDS.index("stiffness")
STIFFNESS_RATE = TABLE_FIELDS.index("stiffness_rate")
DAMPING = TABLE_FIELDS.index("damping")
DAMPING_RATE = TABLE_FIELDS.index("damping_rate")
ERROR = TABLE_FIELDS.index("error")
ERROR_RATE = TABLE_FIELDS.index("error_rate")
ERROR_ACCELERATION = TABLE_FIELDS.index("error_acceleration")
FRICTION_SHARE = TABLE_FIELDS.index("friction_share")
WEAR_ERROR = TABLE_FIELDS.index("wear_error")
WEAR_ERROR_RATE = TABLE_FIELDS.index("wear_error_rate")
WEAR_ERROR_ACCELERATION = TABLE_FIELDS.index("wear_error_acceleration")

#: Per-sample parameters (row of the ``parameters`` array): the first ten are the fields of
#: :class:`gearuq.physics.dynamics.DynamicParameters` of that name, the rest are batch constants.
PARAMETERS: tuple[str, ...] = (
    "support_stiffness",
    "support_damping_pinion",
    "support_damping_gear",
    "static_force",
    "friction_coefficient",
    "backlash",
    "long_sin_pinion",
    "long_cos_pinion",
    "long_sin_gear",
    "long_cos_gear",
    "inverse_mass_pinion",
    "inverse_mass_gear",
    "inverse_equivalent_mass",
    "pinion_angular_frequency",  # omega_1 [rad/s]
    "gear_angular_frequency",
    "teeth_pinion",  # the long-period error of mesh period r is a sine of 2 pi (r + u) / z
    "teeth_gear",
)
N_PARAMETERS = len(PARAMETERS)
SUPPORT_STIFFNESS = PARAMETERS.index("support_stiffness")
SUPPORT_DAMPING_PINION = PARAMETERS.index("support_damping_pinion")
SUPPORT_DAMPING_GEAR = PARAMETERS.index("support_damping_gear")
STATIC_FORCE = PARAMETERS.index("static_force")
FRICTION_COEFFICIENT = PARAMETERS.index("friction_coefficient")
BACKLASH = PARAMETERS.index("backlash")
LONG_SIN_PINION = PARAMETERS.index("long_sin_pinion")
LONG_COS_PINION = PARAMETERS.index("long_cos_pinion")
LONG_SIN_GEAR = PARAMETERS.index("long_sin_gear")
LONG_COS_GEAR = PARAMETERS.index("long_cos_gear")
INVERSE_MASS_PINION = PARAMETERS.index("inverse_mass_pinion")
INVERSE_MASS_GEAR = PARAMETERS.index("inverse_mass_gear")
INVERSE_EQUIVALENT_MASS = PARAMETERS.index("inverse_equivalent_mass")
PINION_ANGULAR_FREQUENCY = PARAMETERS.index("pinion_angular_frequency")
GEAR_ANGULAR_FREQUENCY = PARAMETERS.index("gear_angular_frequency")
TEETH_PINION = PARAMETERS.index("teeth_pinion")
TEETH_GEAR = PARAMETERS.index("teeth_gear")

#: State vector: LOA displacements, p = r_b1 theta1 - r_b2 theta2, off-LOA displacements, then their rates.
STATE: tuple[str, ...] = ("y1", "y2", "p", "x1", "x2", "vy1", "vy2", "vp", "vx1", "vx2")
N_STATE = len(STATE)
Y1 = STATE.index("y1")
Y2 = STATE.index("y2")
P = STATE.index("p")
X1 = STATE.index("x1")
X2 = STATE.index("x2")
VY1 = STATE.index("vy1")
VY2 = STATE.index("vy2")
VP = STATE.index("vp")
VX1 = STATE.index("vx1")
VX2 = STATE.index("vx2")

#: Series recorded at the uniform nodes (first axis of the ``uniform`` record array; only the first one unless
#: the series are kept).
RECORDS: tuple[str, ...] = ("deflection", "mesh_force", "pinion_displacement")
N_RECORDS = len(RECORDS)
RECORD_DEFLECTION = RECORDS.index("deflection")
RECORD_MESH_FORCE = RECORDS.index("mesh_force")
RECORD_PINION_DISPLACEMENT = RECORDS.index("pinion_displacement")

#: Parts of a steady orbit on the linear mesh (last axis of the ``steady`` tables, per state and sub-step node):
#: the state at node s of mesh period r is orbit(s) + Re(e^(2 pi i r / z1) u1(s)) + Re(e^(2 pi i r / z2) u2(s)),
#: with the mesh-periodic orbit and the long-period errors' responses u1, u2 of both shafts, all mesh-periodic
#: (see :func:`gearuq.physics.dynamics._steady_orbit`).
STEADY: tuple[str, ...] = ("orbit", "pinion_real", "pinion_imaginary", "gear_real", "gear_imaginary")
N_STEADY = len(STEADY)
STEADY_ORBIT = STEADY.index("orbit")
STEADY_PINION_REAL = STEADY.index("pinion_real")
STEADY_PINION_IMAGINARY = STEADY.index("pinion_imaginary")
STEADY_GEAR_REAL = STEADY.index("gear_real")
STEADY_GEAR_IMAGINARY = STEADY.index("gear_imaginary")
#: For a record of the deflection alone, the steady tables hold, per sub-step, the parts (:data:`STEADY`) of the
#: deflection and its rate at its start and at its end (one-sided there, before a jump of the tables), row-major.
STEADY_DEFLECTION: tuple[str, ...] = ("deflection_start", "deflection_rate_start", "deflection_end",
                                      "deflection_rate_end")
N_STEADY_DEFLECTION = len(STEADY_DEFLECTION)
STEADY_DEFLECTION_START = STEADY_DEFLECTION.index("deflection_start")
STEADY_DEFLECTION_RATE_START = STEADY_DEFLECTION.index("deflection_rate_start")
STEADY_DEFLECTION_END = STEADY_DEFLECTION.index("deflection_end")
STEADY_DEFLECTION_RATE_END = STEADY_DEFLECTION.index("deflection_rate_end")

#: Pieces of the mesh force law. LINEAR: the paper's mesh, F = k delta + c delta' of any sign. With
#: contact loss: DRIVE (F = k delta + c delta' > 0 and delta > 0), BACK (back-flank contact, F < 0 and
#: delta < -(backlash + e_w)) and FREE (no force).
FREE = 0
DRIVE = 1
BACK = 2
LINEAR = 3
MODES: tuple[str, ...] = ("free", "drive", "back", "linear")
