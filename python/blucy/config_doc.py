"""Comments for the run configuration, so that ``blucy config`` prints it as commented TOML.

One line per key: its meaning, unit and, where it matters, the equation or the docs page. The keys are
the TOML keys of ``blucy_core::config::RunConfig`` (its Rust doc comments say the same); a key without
an entry here is printed without a comment, and ``tests/python/test_help.py`` fails until it has one.
"""

# ruff: noqa: E501  (a table of one-line comments reads better unwrapped)
from __future__ import annotations

import re
from collections.abc import Iterator

from blucy.sensors_doc import SENSOR_COMMENTS, SENSOR_TABLES

__all__ = ["COMMENTS", "TABLES", "commented", "keys"]

#: Comment of each table, printed above its header.
TABLES: dict[str, str] = {
    "sim": "Time stepping, logging and stopping (docs/model.md#the-closed-loop).",
    "sim.envelope": "The safe envelope: leaving it ends the run with status `diverged`.",
    "guidance": "LOS guidance, paper eqs 8-20 (docs/model.md#guidance-eqs-8-20).",
    "controller": "The controller: naismc (the paper's), ismc, fel or pid (docs/model.md).",
    "controller.naismc": "NAISMC with composite learning, eqs 24-35; gains per channel [u, w, r].",
    "controller.naismc.rbf": "The RBF network's grid of Gaussian centres (eq 26).",
    "controller.ismc": "Integral sliding mode baseline (eq 27 without network and observer).",
    "controller.pid": "PID baseline; gains normalised by the design masses m11, m33, m66.",
    "scenario": "What the vehicle meets: uncertainty, disturbance, current, failures (docs/scenarios.md).",
    "scenario.current": "Ocean current: constant plus Gauss-Markov speed and direction, with a depth profile (docs/sea.md).",
    "scenario.current.profile": "How the Gauss-Markov current's speed varies with depth.",
    "scenario.waves": "Linear (Airy) irregular waves from a JONSWAP or Pierson-Moskowitz spectrum (docs/sea.md).",
    "scenario.disturbance": "External disturbance A sin(omega t + phase) (docs/scenarios.md#case-2-uncertainty-and-disturbance).",
    "scenario.thruster_failures": "An injected thruster failure, one table each (also --fail-thruster N@T[:stuck=RPM]).",
    "scenario.tether": "The fibre-optic tether: a lumped-mass cable from a surface attachment to the vehicle (docs/tether.md; also --tether). anchor = [north, east, down] sets the surface attachment at t = 0 (unset: above the first waypoint).",
    "scenario.tether.cable": "The cable; the defaults are a thin fibre-optic ROV tether (docs/tether.md#default-cable).",
    "metrics": "How the metrics are measured (docs/metrics.md).",
    "health": "When the autopilot declares a thruster failed from its rpm feedback (docs/honest-runs.md).",
}

#: Comment of each key, ``"table.key"``.
COMMENTS: dict[str, str] = {
    "sim.dt": "plant integration step (RK4) [s]",
    "sim.control_period": "guidance and controller period [s], an integer multiple of dt (zero-order hold)",
    "sim.duration": "time limit [s]; the run ends with status `time_limit` when it is reached (unset: derived from the mission)",
    "sim.max_log_mb": "largest log a run may keep [MB]; a run whose log would be larger is refused before it starts",
    "sim.decimation": "keep every n-th plant step in the log (1 keeps all)",
    "sim.seed": "seed of the Case 2 parameter uncertainty (and of anything else random)",
    "sim.stop_at_end": "stop when the guidance reports the path complete",
    "sim.envelope.max_roll_deg": "largest admissible |roll| [deg]",
    "sim.envelope.max_pitch_deg": "largest admissible |pitch| [deg] (the Euler kinematics are singular at 90)",
    "sim.envelope.min_depth": "smallest admissible depth of the body origin [m] (negative: above the surface)",
    "sim.envelope.max_depth": "largest admissible depth [m]",
    "sim.envelope.max_speed": "largest admissible speed |[u, v, w]| [m/s]",
    "guidance.mode": '"projection" (default) or "target" (the paper\'s moving desired point; docs/deviations.md)',
    "guidance.u_d": "desired horizontal speed along the path U_d [m/s] (eq 10)",
    "guidance.lookahead": "look-ahead distance Delta [m] (eq 16)",
    "guidance.gamma1": "along-track gain gamma1 [1/s] (eq 13)",
    "guidance.gamma2": "vertical gain gamma2 [1/s] (eq 14)",
    "guidance.gamma3": "heading gain gamma3 [1/s] (eq 20)",
    "guidance.u_max": "upper limit of the speed reference U_r [m/s]",
    "guidance.w_max": "limit of the heave reference |w_r| [m/s]",
    "guidance.r_max": "limit of the yaw-rate reference |r_r| [rad/s]",
    "guidance.cos_min": "lower bound on cos(psi_d - psi_p) in eq 13, in (0, 1]",
    "guidance.acceptance_radius": "circle of acceptance around each waypoint [m]; 0 disables it",
    "guidance.speed_law": '"corrected" (default, what eq 12 gives) or "paper" (eq 13 as printed)',
    "guidance.subtract_sway": "false: u_r = U_r; true: u_r = sqrt(max(U_r^2 - v^2, 0))",
    "guidance.derivative_time_constant": "time constant of the filtered derivative X_r_dot [s]; 0: backward difference",
    "guidance.max_target_lead": "target mode: how far the desired point may run ahead of the vehicle [m]",
    "guidance.rate_limits": "largest rates of [u_r, w_r, r_r] [m/s^2, m/s^2, rad/s^2]; 0 disables (docs/deviations.md)",
    "guidance.integral_gain": "integral LOS gain kappa (drift = ilos)",
    "guidance.crab_adaptation_gain": "adaptive LOS gain gamma_beta [1/(m s)] of the crab-angle estimate (drift = alos)",
    "guidance.drift": '"sideslip" (default, measured crab angle), "current", "alos", "ilos" or "none" (the paper\'s eq 16)',
    "guidance.crab_max": "largest crab-angle correction [rad], in (0, pi/2): ALOS projection, ILOS anti-windup, clamp",
    "guidance.sideslip_time_constant": "time constant of the filter on the measured sideslip [s] (drift = sideslip); 0: unfiltered",
    "guidance.current_observer_gain": "gain of the earth-frame current observer [1/s] (drift = current)",
    "guidance.current_gate_rate": "the current observer updates only while |r| is below this [rad/s]",
    "guidance.turns": '"fillet" (default, turns of turn_radius tangent to both legs) or "switch" (the paper\'s waypoint switching)',
    "guidance.turn_radius": "radius of the fillet arcs [m] (turns = fillet); the turn shrinks as a whole where a leg is too short",
    "guidance.turn_transition": "length of the transition spirals into and out of each fillet arc [m]: the curvature ramps smoothly from 0 to 1/turn_radius; 0: circular arcs",
    "guidance.depth_acceptance": "depth half of the 3-D acceptance [m]: the path is complete at the last waypoint within this of its depth (docs/honest-runs.md)",
    "guidance.depth_first": "hover at a leg's start until within depth_acceptance of its depth, then fly it (false: switch on horizontal position alone, as the paper)",
    "guidance.lookahead_min": "time-varying look-ahead: smallest Delta [m] (0: constant Delta)",
    "guidance.lookahead_decay": "decay rate of the time-varying look-ahead [1/m^2]",
    "controller.kind": '"naismc", "ismc", "fel" or "pid"',
    "controller.naismc.lambda1": "lambda1 of the sliding surface (eq 24) [1/s]",
    "controller.naismc.k1": "K1 of the control law (eq 27) [1/s]",
    "controller.naismc.lambda2": "lambda2 of the estimator surface (eq 29) [1/s]",
    "controller.naismc.k0": "K0 of the state estimator (eq 30) [1/s]",
    "controller.naismc.k_e": "K_E of the composite error (eq 28)",
    "controller.naismc.gamma": "learning rate Gamma of the network (eq 33)",
    "controller.naismc.k_d": "learning rate K_D of the disturbance observer (eq 34)",
    "controller.naismc.epsilon": "boundary layer of tanh(E_x / epsilon), which replaces sgn (paper §4.2)",
    "controller.naismc.d_max": "projection of D_hat onto [0, d_max] [m/s^2, m/s^2, rad/s^2]; 0: the paper's eq 34",
    "controller.naismc.sigma": "leakage on W_hat; 0: the paper's eq 33 (docs/deviations.md)",
    "controller.naismc.w_max": "ball projection ||W_hat|| <= w_max; 0 disables it",
    "controller.naismc.freeze_on_saturation": "hold integral and adaptation of a channel that saturated (anti-windup)",
    "controller.naismc.use_network": "use the RBF network Delta_hat (ablation switch)",
    "controller.naismc.use_observer": "use the adaptive disturbance observer D_hat (ablation switch)",
    "controller.naismc.use_composite": "composite learning: state estimator and K_E (false: FEL)",
    "controller.naismc.rbf.nodes": "number of centres along u, w, r (1-9 each)",
    "controller.naismc.rbf.lower": "lowest centre along u [m/s], w [m/s], r [rad/s]",
    "controller.naismc.rbf.upper": "highest centre along u, w, r",
    "controller.naismc.rbf.width_scale": "Gaussian width as a multiple of the grid spacing",
    "controller.ismc.lambda1": "lambda1 of the sliding surface (eq 24) [1/s]",
    "controller.ismc.k1": "K1 (eq 27) [1/s]",
    "controller.ismc.k_s": "fixed switching gain [m/s^2, m/s^2, rad/s^2]",
    "controller.ismc.epsilon": "boundary layer of tanh(S / epsilon)",
    "controller.ismc.freeze_on_saturation": "hold the integral of a channel that saturated",
    "controller.pid.surge_kp": "surge proportional gain on u - u_r [1/s]",
    "controller.pid.surge_ki": "surge integral gain [1/s^2]",
    "controller.pid.depth_kp": "depth proportional gain on z_e [1/s^2]",
    "controller.pid.depth_ki": "depth integral gain [1/s^3]",
    "controller.pid.depth_kd": "depth derivative gain on w - w_r [1/s]",
    "controller.pid.heading_kp": "heading proportional gain on psi_e [1/s^2]",
    "controller.pid.heading_ki": "heading integral gain [1/s^3]",
    "controller.pid.heading_kd": "heading derivative gain on r - r_r [1/s]",
    "controller.pid.integral_limit": "clamp of the integral terms, surge, depth, heading [m/s^2, m/s^2, rad/s^2]",
    "controller.pid.damping_feedforward": "add the design model's damping at the reference",
    "controller.pid.freeze_on_saturation": "hold the integrator of a channel that saturated",
    "scenario.name": "name shown in tables and file names",
    "scenario.uncertainty": "relative parameter uncertainty of the plant (0.05: uniform ±5 %, seeded by sim.seed)",
    "scenario.water_depth": "water depth at the site [m]: finite-depth wave dispersion, the power-law profile; the mission must be shallower",
    "scenario.current.constant": "constant, uniform current [north, east, down] [m/s], added to the Gauss-Markov part",
    "scenario.current.speed": "mean speed V_0 of the Gauss-Markov current at the profile's reference depth [m/s]",
    "scenario.current.direction_deg": "mean direction: degrees the current flows towards, clockwise from north",
    "scenario.current.speed_sigma": "stationary standard deviation of the speed [m/s] (0: steady speed)",
    "scenario.current.speed_time_constant": "correlation time 1/mu of the speed [s] (Fossen 2021, §10.3)",
    "scenario.current.speed_min": "lower bound of the speed [m/s]",
    "scenario.current.speed_max": "upper bound of the speed [m/s]",
    "scenario.current.direction_sigma_deg": "stationary standard deviation of the direction [deg] (0: steady direction)",
    "scenario.current.direction_time_constant": "correlation time 1/mu of the direction [s]",
    "scenario.current.direction_max_deviation_deg": "largest deviation of the direction from its mean [deg]",
    "scenario.current.vertical_angle_deg": "vertical angle alpha_c of the Gauss-Markov current, positive down [deg]",
    "scenario.current.profile.kind": '"uniform", "power" or "table": how the speed varies with depth',
    "scenario.current.profile.reference_depth": "depth at which the configured speed holds (power) [m]",
    "scenario.current.profile.exponent": "exponent p of the power law (1/7 for a tidal current)",
    "scenario.current.profile.table": "(depth [m], factor) points, depths increasing (table)",
    "scenario.waves.hs": "significant wave height H_s = 4 sqrt(m_0) [m] (0: calm water)",
    "scenario.waves.tp": "peak period T_p [s]",
    "scenario.waves.direction_deg": "main direction: degrees the waves travel towards, clockwise from north",
    "scenario.waves.spectrum": '"jonswap" or "pierson-moskowitz"',
    "scenario.waves.gamma": "JONSWAP peak enhancement factor gamma (1 to 7)",
    "scenario.waves.spreading": "directional spreading exponent n of cos^n (0: long-crested)",
    "scenario.waves.components": "number of wave components (1 to 128), seeded random phases",
    "scenario.disturbance.enabled": "apply the disturbance at all (Case 1: false)",
    "scenario.disturbance.translational_amplitude": "translational amplitude (m/s^2 or N, see reading); paper: 0.05",
    "scenario.disturbance.rotational_amplitude": "rotational amplitude [N m]; paper: 1.0",
    "scenario.disturbance.omega": "angular frequency [rad/s]; paper: 0.1",
    "scenario.disturbance.phase": "phase [rad]; paper: 0",
    "scenario.disturbance.reading": '"acceleration" (default: times the DOF\'s mass) or "force" (N)',
    "scenario.thruster_failures.thruster": "number of the failing thruster, 1-6 (1-based, vehicle file order, as rpm_1..rpm_6)",
    "scenario.thruster_failures.time": "time of the failure [s]",
    "scenario.thruster_failures.mode": '"dead" (0 rpm) or "stuck" (at stuck_rpm)',
    "scenario.thruster_failures.stuck_rpm": "the rpm it is stuck at (mode stuck)",
    "scenario.tether.enabled": "fly on the tether (its wrench is an external force on the plant, its state advances with the vehicle)",
    "scenario.tether.attachment": '"fixed" (at anchor) or "vessel" (a support vessel starting at anchor, moving at vessel_velocity)',
    "scenario.tether.anchor": "surface attachment at t = 0 [north, east, down] [m] (unset: at the surface above the first waypoint)",
    "scenario.tether.vessel_velocity": 'velocity of the support vessel [north, east, down] [m/s] (attachment = "vessel")',
    "scenario.tether.vehicle_point": "attachment point on the vehicle, body axes from the body origin [m]",
    "scenario.tether.snapshot_interval": "interval between the snapshots of the cable's shape kept for the figures [s]",
    "scenario.tether.cable.length": "unstretched length paid out L [m]",
    "scenario.tether.cable.diameter": "outer diameter d [m]",
    "scenario.tether.cable.mass_per_metre": "mass per metre in air [kg/m]",
    "scenario.tether.cable.weight_in_water": "weight in water per metre w (weight minus buoyancy, positive sinks) [N/m]",
    "scenario.tether.cable.cd_normal": "normal drag coefficient C_dn on the diameter (eq T3)",
    "scenario.tether.cable.cd_tangential": "tangential (skin-friction) drag coefficient C_dt on the wetted surface pi d (eq T3)",
    "scenario.tether.cable.axial_stiffness": "axial stiffness EA [N] (eq T2)",
    "scenario.tether.cable.axial_damping_ratio": "damping ratio of one segment's axial mode (Kelvin-Voigt), in [0, 1)",
    "scenario.tether.cable.segments": "number of lumped-mass segments n, 2 to 64 (docs/tether.md: the convergence table)",
    "scenario.tether.cable.water_density": "density of the water around the cable [kg/m^3]",
    "metrics.turn_window": "length of path centred on each waypoint that counts as a turn [m]",
    "metrics.settle_time": "initial transient left out of the tracking-error RMS values [s]",
    "health.threshold": "largest tolerated |reported - expected| shaft speed, as a fraction of max_rpm",
    "health.detection_time": "how long the deviation must last before the thruster is declared failed [s]",
}

_TABLE = re.compile(r"^\[\[?([A-Za-z0-9_.]+)\]\]?\s*$")
TABLES.update(SENSOR_TABLES)
COMMENTS.update(SENSOR_COMMENTS)

_KEY = re.compile(r"^([A-Za-z0-9_]+)\s*=")


def _walk(text: str) -> Iterator[tuple[str, str | None, str | None]]:
    """Each line of a TOML text with the table it opens (or ``None``) and its ``table.key`` (or ``None``)."""
    table = ""
    for line in text.splitlines():
        if m := _TABLE.match(line):
            table = m.group(1)
            yield line, table, None
        elif k := _KEY.match(line):
            yield line, None, f"{table}.{k.group(1)}" if table else k.group(1)
        else:
            yield line, None, None


def commented(text: str) -> str:
    """``text`` (a run configuration as TOML) with a comment above every table and key known here.

    Parameters
    ----------
    text : str
        TOML as written by ``Config.to_toml`` / ``Config.default_toml``.

    Returns
    -------
    str
        The same TOML with comment lines added; parsing it gives the same configuration.
    """
    out: list[str] = []
    for line, table, key in _walk(text):
        note = TABLES.get(table) if table is not None else COMMENTS.get(key) if key is not None else None
        if note is not None:
            out.append(f"# {note}")
        out.append(line)
    return "\n".join(out) + ("\n" if text.endswith("\n") else "")


def keys(text: str) -> list[str]:
    """Every ``table.key`` of a TOML configuration text, in order (for the tests)."""
    return [key for _, _, key in _walk(text) if key is not None]
