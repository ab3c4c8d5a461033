"""Physical parameters: one home for every number, each with its source.

The numbers, and pure helpers of numbers (``snow_strength_pa``). What is built of them cites
these sources too: the vehicles in ``snowcontact.vehicles``, the snow cover in ``snowcontact.snow``.

Sources:
    [R] Bodie, Parker, Stott, Elder, "Snow-Covered Obstacles' Effect on Vehicle
        Mobility", ERDC report, Nov 2020 (``../shared/reference``), section 3.
    [N] README.md, "Readings of the report": this project's readings of the report's gaps,
        items N2-N12 (cited as [N] section 2 ... 12).
    [T] 37x12.5R16.5 HMMWV tyre: unloaded radius 0.4699 m as in public HMMWV
        multibody models (assumption, the report gives none).
    [C] Richmond, "Terrain and vehicle dynamics of the CRREL shallow snow model",
        CRREL Report 95-7 ([N] section 3): final density of
        snow compacted by a tyre, by contact pressure; tests spanned 10-37 cm of
        snow at 0.11-0.25 g/cm^3. Shoop, ERDC/CRREL TR-01-16, gives the same range
        (0.5-0.65 g/cm^3) for tyre-compacted snow. Its eq. 7, the "significantly improved"
        sinkage algorithm, replaces that table by a final density linear in contact pressure
        (its plot of predicted against measured sinkage compares "Eq 1 and 7" with "Eq 1
        with Table of Values for rho_f", on its page 16); the
        equation is an image lost in the only copy at hand (coldregionsresearch.tpub.com,
        CR95_07), so its constants are as two independent public restatements give them,
        not read off the report. Its eq. 8 fits the motion resistance
        of leading and trailing axles to a database of field tests of wheeled vehicles.
    [S] Shoop, "Finite element modeling of tire-terrain interaction", ERDC/CRREL
        TR-01-16, 2001, Table 11: measured snow depth, sinkage, motion resistance
        coefficient and density of CIV tyres (radius 0.38 m) in the field.
    [W] Wong, "Theory of Ground Vehicles" ([N] section 12):
        Mohr-Coulomb shear strength of snow covers, cohesion 1-6 kPa, friction
        angle about 20 degrees; rolling resistance of tyres on hard surfaces.
        Bulldozing resistance of the soil (here snow) a wheel or blade pushes ahead of it, from the passive earth
        pressure: R_b = b (0.67 c z K_pc + 0.5 gamma z^2 K_pgamma), K_pc = (N_c - tan phi) cos^2 phi, K_pgamma =
        (2 N_gamma / tan phi + 1) cos^2 phi, with Terzaghi's bearing capacity factors N_c, N_gamma [Z].
    [Z] Terzaghi, "Theoretical Soil Mechanics", 1943: bearing capacity factors of general shear failure,
        N_q = e^(2 (3 pi / 4 - phi / 2) tan phi) / (2 cos^2(45 deg + phi / 2)), N_c = (N_q - 1) cot phi; N_gamma
        has no closed form, its value at 20 degrees (3.64) is Kumbhojkar's evaluation of Terzaghi's own mechanism
        (Journal of Geotechnical Engineering 119 (3), 1993) as foundation-engineering texts tabulate it (Terzaghi's
        chart reads about 5).
    [H] Commonly published M998 HMMWV data: 6.2 L diesel, 339 N m (250 lb ft)
        peak torque; 3-speed automatic, first gear 2.48; transfer case 1.0
        (high); axle 2.73; geared hubs 1.92; track width 1.82 m (71.6 in).
    [P] Project Chrono's HMMWV model (github.com/projectchrono/chrono,
        ``src/chrono_models/vehicle/hmmwv/HMMWV_Chassis.cpp`` and
        ``data/vehicle/hmmwv/chassis/HMMWV_Chassis.json``): chassis mass 2,086.52 kg,
        moments of inertia about its centre of mass 1,078.52 / 2,955.66 / 3,570.20 kg m^2
        (roll / pitch / yaw), no products of inertia.
    [F] Filhol and Sturm, "The smoothing of landscapes during snowfall with no wind",
        Journal of Glaciology 65 (250), 2019: vertically falling snow attenuates
        topographic relief at horizontal scales up to about the snow depth, driven by
        the surface's curvature ([N] section 13). Veitinger, Sovilla and Purves
        (The Cryosphere 8, 2014) find the same multi-scale smoothing of winter terrain.
    [G] ISO 16610-21 (Gaussian profile filter): the Gaussian weighting function
        that passes 50 % of a sinusoid's amplitude at its cut-off wavelength.
"""

from __future__ import annotations

import math

STANDARD_GRAVITY_MPS2 = 9.80665
"""Standard gravity (assumption: the report does not state its g)."""

MEASURED_BUMP1_SNOW_REDUCTION_PERCENT = {"wheel_force": 45.0, "body_accel": 43.0}
"""[R] section 2: 14.5 cm of snow reduced the variation of the wheel force the transducers measured (its vertical
component) by 45 % and of the body acceleration by 43 % on bump 1, %."""

# Modified Wong sinkage regression constants [R] eqs. 4-6.
SNOW_STRENGTH_PA_PER_GCC = 48.36e3
"""C_r: snow strength per unit initial density, Pa per g/cm^3 [R]."""
FINAL_DENSITY_GCC = 0.416604
"""rho_f: final-density regression constant, g/cm^3 [R]."""
FINAL_DENSITY_WIDTH_M = 0.614817
"""b_s: final-density width constant, m [R]."""

CRREL_FINAL_DENSITY_GCC: tuple[tuple[float, float], ...] = ((0.0, 0.50), (210e3, 0.55), (350e3, 0.60), (700e3, 0.65))
"""[C]: (contact pressure above which it applies, Pa; final density of compacted snow, g/cm^3)."""
CRREL_EQ7_FINAL_DENSITY_GCC = 0.519
"""[C] eq. 7: the final density of snow compacted by a tyre at zero contact pressure, g/cm^3."""
CRREL_EQ7_FINAL_DENSITY_GCC_PER_KPA = 0.0023
"""[C] eq. 7: its growth with the contact pressure, g/cm^3 per kPa; capped at ``ICE_DENSITY_GCC`` (reached at
173 kPa)."""
ICE_DENSITY_GCC = 0.917
"""Density of ice, the bound no compacted snow exceeds."""
MIN_SNOW_DENSITY_GCC = 0.01
"""The lightest snow a cover may have, g/cm^3 (assumption: the lightest new snow measured, cold dry flakes, is
about 0.01 g/cm^3; below it a cover is not snow)."""
HMMWV_GROUND_CLEARANCE_M = 0.406
"""16 in, the M998 HMMWV's ground clearance as commonly published ([N] section 12). The
low-ground-pressure preset keeps it (assumption: the report gives it the HMMWV's body and
vibration properties)."""


DEPOSITION_CUTOFF_PER_DEPTH = 1.0
"""Cut-off wavelength of the deposited snow surface's smoothing of the ground, per metre of snow depth [F]:
relief at wavelengths below about the depth is attenuated, longer relief is carried up through the snow. Read
as a Gaussian low-pass whose cut-off (50 % of the amplitude passes [G]) is the depth itself (assumption: [F]
states the scale, not the filter's shape; a curvature-driven deposition rate is a diffusion, whose kernel is a
Gaussian)."""
GAUSSIAN_SIGMA_PER_CUTOFF = math.sqrt(math.log(2.0) / 2.0) / math.pi
"""Standard deviation of [G]'s Gaussian weighting function per metre of cut-off wavelength (about 0.187)."""


MAX_SNOW_DEPTH_M = 10.0
"""Deepest snow a run accepts, m (assumption): above any seasonal snowpack a wheeled vehicle meets (the
deepest level snow in the mobility literature, e.g. CRREL 95-7, is under 2 m); the validity warnings say much
earlier where the laws leave their range. A bound, so that no input is silently extrapolated to nonsense."""
SNOW_COHESION_PA = 1.0e3
"""Snow cohesion c of the Mohr-Coulomb traction limit: the low end of [W]'s 1-6 kPa (assumption: fresh,
shallow snow; the report gives no shear data)."""
SNOW_FRICTION_ANGLE_DEG = 20.0
"""Snow internal friction angle phi of the traction limit [W]."""
TERZAGHI_NGAMMA_AT_20_DEG = 3.64
"""N_gamma of [Z] at ``SNOW_FRICTION_ANGLE_DEG`` (20 degrees)."""
_PHI_RAD = math.radians(SNOW_FRICTION_ANGLE_DEG)
_TERZAGHI_NQ = math.exp(2.0 * (0.75 * math.pi - _PHI_RAD / 2.0) * math.tan(_PHI_RAD)) / (
    2.0 * math.cos(math.pi / 4.0 + _PHI_RAD / 2.0) ** 2
)
BULLDOZING_KPC = ((_TERZAGHI_NQ - 1.0) / math.tan(_PHI_RAD) - math.tan(_PHI_RAD)) * math.cos(_PHI_RAD) ** 2
"""K_pc of [W]'s bulldozing resistance for snow of ``SNOW_FRICTION_ANGLE_DEG``: 15.30 (N_c = 17.69 [Z])."""
BULLDOZING_KPGAMMA = (2.0 * TERZAGHI_NGAMMA_AT_20_DEG / math.tan(_PHI_RAD) + 1.0) * math.cos(_PHI_RAD) ** 2
"""K_pgamma of [W]'s bulldozing resistance for snow of ``SNOW_FRICTION_ANGLE_DEG``: 18.54."""
BULLDOZING_COHESION_SHARE = 0.67
"""The share of the cohesion [W]'s bulldozing resistance takes (Terzaghi's local shear failure, c' = 2 c / 3)."""
BARE_GROUND_FRICTION = 0.8
"""Peak tyre-ground friction coefficient on bare ground (assumption: dry asphalt or concrete, 0.8-0.9
in [W]; the test lane's surface is not given)."""
ROLLING_RESISTANCE_COEFFICIENT = 0.015
"""Rolling resistance of the tyre itself (its hysteresis), a share of its normal load (assumption: an
off-road radial tyre at road inflation on a hard surface, [W] gives 0.01-0.02). The snow's compaction
resistance comes on top of it."""
HMMWV_WHEEL_TORQUE_LIMIT_NM = 339.0 * 2.0 * 2.48 * 1.0 * 2.73 * 1.92 / 4
"""Largest drive torque per wheel, N m: [H]'s engine torque through a torque converter stall ratio of
2.0 (assumption), first gear, high range, axle and hubs, shared by four driven wheels (full-time
four-wheel drive): about 2.2 kN m, a tractive force of about 0.7 of a corner's weight."""
HMMWV_TRACK_WIDTH_M = 1.82
"""[H]: between tyre centre lines; the belly between the tracks is this minus a tyre width."""
TRAILING_RESISTANCE_COEFFICIENTS = (0.0475, 0.0246)
"""[C] eq. 8: the motion resistance of the second and the third wheel through the snow of a wheel track, per
newton of its load and per unit of the depth ratio (``TRAILING_DEPTH_SCALE_M``). [C] found that a term for a
fourth axle added little and forced the third's coefficient negative, a physical impossibility, and kept none:
later wheels meet the rolling resistance only.
Read as the snow's part, on top of ``ROLLING_RESISTANCE_COEFFICIENT`` ([C] subtracts the hard-surface resistance of
its measured tyres); the fit's snow was 10-37 cm deep."""
TRAILING_DEPTH_SCALE_M = 0.22
"""[C] eq. 8: the depth ratio is h / 0.22 m in snow deeper than 0.22 m and 1 otherwise, for the snow falling back
into the rut behind a leading wheel in deep snow, m."""
LONGITUDINAL_STIFFNESS_N_PER_M = 1.0e6
"""Fore-aft stiffness of a wheel carrier on its suspension bushings, N/m (assumption: 1 mm per kN,
the order of heavy off-road vehicles; no HMMWV value is published)."""
LONGITUDINAL_DAMPING_RATIO = 0.5
"""Damping of that fore-aft mode on the unsprung mass (assumption: rubber bushings, well damped)."""
SPEED_CONTROL_TIME_CONSTANT_S = 0.25
"""Speed controller: proportional gain = moving mass / this, N per m/s (assumption: a driver holding a
crawling speed over an obstacle answers a loss of 1 km/h with about 1 m/s^2 of the vehicle's mass, so a
stalling vehicle gets its full torque)."""
SPEED_CONTROL_INTEGRAL_TIME_S = 1.0
"""Speed controller integral time, s: integral gain = proportional gain / this (assumption)."""


def snow_strength_pa(density_gcc):
    """P_w = C_r rho_0 ([R] eq. 5), Pa; scalars or arrays."""
    return SNOW_STRENGTH_PA_PER_GCC * density_gcc


# Left-front HMMWV corner [R] section 4: vehicle-scale spring rates, estimated
# unsprung mass, selected damper, tyre width.
HMMWV_SPRING_STIFFNESS_N_PER_M = 79_000.0
HMMWV_TIRE_STIFFNESS_N_PER_M = 339_000.0
HMMWV_UNSPRUNG_MASS_KG = 65.0
HMMWV_DAMPING_N_S_PER_M = 4_325.0
HMMWV_TIRE_WIDTH_M = 0.33
HMMWV_TIRE_RADIUS_M = 0.4699  # [T]
BELLY_WIDTH_M = HMMWV_TRACK_WIDTH_M - HMMWV_TIRE_WIDTH_M
"""Width of the belly between the tracks that drags in deep snow, m: the track width less a tyre width
([H], [R]; that the flat underside spans it is an assumption)."""
HMMWV_SPRUNG_FREQUENCY_HZ = 1.74
"""[R]: m_s is not given; it follows from this frequency [N] section 2."""
HMMWV_GROUND_PRESSURE_KPA = 55.0
"""Assumption [N] section 7: not in [R], consistent with its chirp results."""
GROUND_PRESSURE_RANGE_KPA = (1.0, 1000.0)
"""Plausible static ground pressures of wheeled and tracked vehicles (assumption); outside it the
contact area is absurd (0.01 kPa would be 700 m^2 under one HMMWV wheel)."""
LGP_GROUND_PRESSURE_KPA = 13.8
"""[R] section 5: low-ground-pressure vehicle, HMMWV vibration properties."""

HMMWV_SPRUNG_MASS_KG = HMMWV_SPRING_STIFFNESS_N_PER_M / (2 * math.pi * HMMWV_SPRUNG_FREQUENCY_HZ) ** 2


# Half-car data [N] section 8 (public HMMWV multibody model data, derived from
# Aardema, TACOM TR 13337): assumptions, since the report gives one corner only.
HMMWV_WHEELBASE_M = 3.302
HMMWV_CG_BEHIND_FRONT_AXLE_M = 1.593
BELLY_LENGTH_M = HMMWV_WHEELBASE_M - HMMWV_TIRE_RADIUS_M
"""Length of the belly that rests on deep snow, m: the wheelbase less a tyre radius, the underside between the
wheels (assumption: the HMMWV's flat belly pan is not published; 2.83 m)."""
BELLY_MAX_PRESSURE_PER_STRENGTH = 4.0
"""Highest Wong pressure under the belly, per P_w (numerics, an assumption): the law's pressure grows without
bound as the snow under the belly nears z_w, and its stiffness A P_w e^(p / P_w) / z_w with it; held at 4 P_w
(98 % of z_w compacted, some 50 kPa at 0.25 g/cm^3, eight times the HMMWV's weight over its belly) the belly's
stiffness stays within the explicit step's reach."""
HMMWV_PITCH_GYRATION_RADIUS_M = 1.19
HMMWV_SEAT_BEHIND_FRONT_AXLE_M = 0.78
"""Driver seat position (assumption: the report's sensor location is not given)."""


# Full-vehicle data: the body's roll and yaw inertia [P], the track [H], the cab on its
# body mounts (assumptions: no public HMMWV body-mount data was found).
CHRONO_HMMWV_CHASSIS_MASS_KG = 2086.52
"""[P]: the mass of Chrono's HMMWV chassis, kg."""
CHRONO_HMMWV_CHASSIS_INERTIA_KG_M2 = (1078.52, 2955.66, 3570.20)
"""[P]: its roll, pitch and yaw moments of inertia about its centre of mass, kg m^2."""
HMMWV_ROLL_GYRATION_RADIUS_M = math.sqrt(CHRONO_HMMWV_CHASSIS_INERTIA_KG_M2[0] / CHRONO_HMMWV_CHASSIS_MASS_KG)
"""sqrt(I_xx / m) of [P]'s chassis, 0.719 m, applied to our body mass. [P]'s pitch radius,
sqrt(I_yy / m) = 1.190 m, agrees with ``HMMWV_PITCH_GYRATION_RADIUS_M``."""
HMMWV_YAW_GYRATION_RADIUS_M = math.sqrt(CHRONO_HMMWV_CHASSIS_INERTIA_KG_M2[2] / CHRONO_HMMWV_CHASSIS_MASS_KG)
"""sqrt(I_zz / m) of [P]'s chassis, 1.308 m (no yaw joint: it only makes the inertia a body's)."""
CAB_MASS_FRACTION = 0.2
"""Share of the body mass in the cab: shell, doors, seats and a crew of two, about 510 kg of the
2,554 kg body (assumption; the rest, frame, engine, drivetrain and cargo bed, stays on the frame)."""
CAB_BEHIND_FRONT_AXLE_M = 1.2
"""Cab centre of mass behind the front axle, m (assumption: the crew compartment spans from the
firewall, about 0.3 m behind the front axle, to behind the rear seats, about 2.1 m)."""
CAB_HEIGHT_ABOVE_CG_M = 0.35
"""Cab centre of mass above the body's centre of mass, m (assumption: the crew sit above the frame)."""
CAB_SIZE_M = (1.8, 1.9, 1.1)
"""Cab length, width and height, m, of the uniform box that gives its inertia (assumption: the crew
compartment within the HMMWV's 2.16 m body width)."""
CAB_MOUNT_SPACING_M = (1.5, 1.2)
"""Distance between the body mounts along and across the vehicle, m: four mounts at the corners of
a rectangle centred under the cab's centre of mass, at its floor (assumption)."""
CAB_MOUNT_HEIGHT_M = 0.1
"""Height of a body mount, frame to cab floor, m (assumption; the length of its spring)."""
CAB_MOUNT_FREQUENCY_HZ = 10.0
"""Heave frequency of the cab on its four mounts with the frame held, Hz (assumption: the middle of
8-12 Hz, taken for the rubber body mounts of light trucks; no published HMMWV mount rate was found).
It lies above the 1.74 Hz body mode and the 4-8 Hz band where ISO 2631-1's W_k weighting peaks, and
below the 11.5 Hz wheel hop. Each mount's stiffness follows from it."""
CAB_MOUNT_DAMPING_RATIO = 0.15
"""Damping ratio of that mode (assumption: plain rubber mounts, 0.1-0.2)."""
SEAT_LEFT_OF_CENTRE_M = HMMWV_TRACK_WIDTH_M / 4
"""Driver seat left of the centre line (the HMMWV drives on the left), m: half the half-track, 0.455 m
(assumption; [P]'s driver frames disagree: 0.27 m to either side in HMMWV_Chassis.cpp's versions,
0.5 m in its JSON)."""
