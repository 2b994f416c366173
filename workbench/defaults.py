"""Every default the design-study schema applies, with its unit and where it comes from.

A design file that leaves a key out gets the value here (:mod:`workbench.studies.schema`
reads these names; the design file reference in the README lists the same values).
``None`` means "not set": the schema then derives the value (stated beside it). SI units.
"""

from __future__ import annotations

# -- [body] -------------------------------------------------------------------------------
#: Where the body's links to immovable parts hang: the inertial frame (a shaker's input).
ANCHORS = "inertial"  # README, design file reference: anchors = "inertial" or "cab"
#: Name of a body given by explicit masses and links.
BODY_NAME = "body"  # the workbench's label for an explicit body
#: Stiffness of an explicit body link, N/m.
LINK_STIFFNESS = 0.0  # an absent c: the link has no spring
#: Damping of an explicit body link, N s/m.
LINK_DAMPING = 0.0  # an absent d: the link has no damper

# -- [suspension] -------------------------------------------------------------------------
#: Whether buffers act past the travel limit.
END_STOPS = True  # README, design file reference: end_stops = true
#: Stiffness of the end-stop buffers, N/m.
END_STOP_STIFFNESS = 2.0e5  # README, design file reference
#: Damping of the end-stop buffers, N s/m.
END_STOP_DAMPING = 500.0  # README, design file reference
#: Which travel the results report as ``travel``.
TRAVEL_KIND = "max"  # the paper's criterion: the maximum stroke (README, travel_kind)

# -- [excitation] -------------------------------------------------------------------------
#: Time excluded from every metric, s.
TRANSIENT = 0.0  # none unless the design states one (README: transient)
#: Corner of the drift-removal high-pass, Hz.
HIGHPASS_HZ = 0.2  # README, design file reference: highpass_hz = 0.2
#: Order of the drift-removal high-pass (at least 2, else displacement drifts).
HIGHPASS_ORDER = 2  # README, design file reference: highpass_order = 2
#: Seed of the synthesised excitation.
EXCITATION_SEED = 0  # the workbench's choice: a fixed, reproducible record
#: Unit of a measured record's acceleration column (the short form).
RECORD_UNIT = "m/s2"  # README, "Measured records as the input": unit = "m/s2"
#: Minimum samples a period of the body's highest mode (``fs`` check, not overridable).
SAMPLES_PER_PERIOD = 20  # README, design file reference: fs comment

# -- [loop] -------------------------------------------------------------------------------
#: Controller rate, Hz; ``None``: the excitation's ``fs``.
LOOP_RATE = None  # README, "The loop a point will run in": default fs
#: Measurement-to-command delay, s; ``None``: one controller sample.
LOOP_DELAY = None  # README, "The loop a point will run in": default one sample
#: Rms of a sensor's white noise (m for the stroke sensor, m/s2 for the accelerometer).
SENSOR_NOISE_RMS = 0.0  # a noiseless sensor unless the design states one
#: Corner of a sensor's anti-alias filter, Hz; ``None``: no filter.
ANTIALIAS_HZ = None  # README, "The loop a point will run in": optional
#: Order of a sensor's Butterworth anti-alias filter.
ANTIALIAS_ORDER = 2  # README, design file reference: antialias_order = 2
#: Seed of the sensors' noise.
NOISE_SEED = 0  # README, design file reference: noise_seed = 0

# -- controlled systems ([semi-active], [active], [ideal]) --------------------------------
#: How the controller measures q̇1.
VELOCITY = "accelerometer"  # the paper's chain (README: velocity, default "accelerometer")
#: High-pass of the accelerometer's integrator, Hz.
VELOCITY_HIGHPASS_HZ = 0.1  # the paper's chain (README: velocity_highpass_hz 0.1 Hz)
#: Force bandwidth of the ideal actuator, Hz.
IDEAL_BANDWIDTH_HZ = 10.0  # README, design file reference: [ideal] bandwidth_hz = 10.0
#: Force limit of the ideal actuator, N.
IDEAL_MAX_FORCE = 2000.0  # README, design file reference: [ideal] max_force = 2000.0
#: Force bandwidth of the MR damper for the export's rate check, Hz.
SEMI_ACTIVE_BANDWIDTH_HZ = 30.0  # the workbench's estimate for the UTFSM MR damper
#: Force bandwidth of the active element, Hz; ``None``: 1/(2π tau) of the muscle pair.
ACTIVE_BANDWIDTH_HZ = None  # its pressure lag (README: [active] tau)

# -- [pareto] -----------------------------------------------------------------------------
#: Bounds of k1, N/m.
K1_BOUNDS = (-3.0e5, 5.0e4)  # the workbench's box for the shipped seats
#: Bounds of k2, N s/m.
K2_BOUNDS = (-1.0e5, 1.0e4)  # README, design file reference: k2 = [-1.0e5, 1.0e4]
#: Points of a front.
POINTS = 10  # README, design file reference: points = 10
#: Starts of each point's NLP.
STARTS = 3  # README, design file reference: starts = 3
#: Seed of the random starts.
PARETO_SEED = 0  # the workbench's choice: reproducible starts
#: The abscissa rule's margin, 1/s; ``None``: off.
MARGIN = None  # README, design file reference: margin off by default
#: Least damping ratio of every mode of the sampled loop.
MIN_DAMPING = 0.1  # README, "The margin rule": default 0.1
#: Dead time added for the delay check, s.
EXTRA_DELAY = 0.005  # README, "The margin rule": default 5 ms more
#: Width of the NLP's smoothed element rules.
SMOOTHING = 0.05  # README, "How the front is traced": smoothing
#: Kreisselmeier–Steinhauser sharpness, relative to the travel limit.
KS_RHO = 200.0  # README, design file reference: ks_rho = 200.0
#: The NLP's transcription.
TRANSCRIPTION = "single_shooting"  # README, design file reference
#: Segments of a multiple-shooting transcription.
SEGMENTS = 8  # the workbench's choice
#: Ipopt iterations per solve.
MAX_ITER = 40  # the workbench's choice
#: Outer ε corrections per point after the exact re-evaluation (not a study key).
CORRECTIONS = 4  # the workbench's choice
#: Fresh records each front point is re-evaluated on.
SPREAD_SEEDS = 20  # README, "How the front is traced": 20 fresh records
#: Exact evaluations polishing each answer; ``None``: 24 with an nlp_element, else 0.
POLISH = None  # README, "How the front is traced": polish
