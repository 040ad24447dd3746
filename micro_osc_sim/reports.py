"""Plain-data reports about a scene's model (used by the CLI and the docs generators)."""

from __future__ import annotations

import math

import numpy as np

from micro_osc_sim.scene.schema import Scene
from micro_osc_sim.solver.model import build_model


def modes_report(scene: Scene) -> dict:
    """Frequencies (rad/s, Hz, ascending), damping ratios, k_mv (N·m/V), free amplitude (m)."""
    from micro_osc_sim.solver.model import unbuildable

    model = build_model(scene)
    beam = model.beam
    om = scene.piezo.calibration_omega
    v = scene.piezo.calibration_voltage
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            amp = model.k_mv * v * abs(beam.piezo_frequency_response(
                scene.sphere.contact_point, om))
    except (ArithmeticError, FloatingPointError, ValueError) as e:
        raise unbuildable(scene, e) from None
    if not math.isfinite(amp):
        raise unbuildable(scene, "a non-finite free amplitude")
    return {
        "scene": scene.name,
        "n_modes": beam.n_modes,
        "residual_flexibility": beam.residual,
        "omega_rad_s": [float(w) for w in beam.omega],
        "frequency_hz": [float(w / (2 * math.pi)) for w in beam.omega],
        "damping_ratio": [float(z) for z in beam.zeta],
        "k_mv": model.k_mv,
        "k_mv_calibrated": model.k_mv_calibrated,
        "free_amplitude_m": amp,
        "drive_voltage": v,
        "drive_omega": om,
        "contact_point_m": scene.sphere.contact_point,
        **({"planar": planar_modes(scene)} if scene.plane is not None else {}),
    }


def planar_modes(scene: Scene) -> dict:
    """A planar scene's fingers as the planar model has them (``planar.build``): per finger
    and bending direction ("y" vertical, "z" lateral: the drive's ``direction`` picks the
    pushing finger's family) the retained modes' ω (rad/s), f (Hz) and damping ratio
    ζ_n = C ω_n / 2 (Kelvin-Voigt; a spring tip's own ζ)."""
    from micro_osc_sim.planar.build import build_planar

    out = {}
    for f in build_planar(scene).model.fingers:
        out[f.name] = {}
        for direction, m in (("y", f.modes_y), ("z", f.modes_z)):
            out[f.name][direction] = {
                "omega_rad_s": [float(w) for w in m.omega],
                "frequency_hz": [float(w / (2 * math.pi)) for w in m.omega],
                "damping_ratio": [float(m.damping_c * w / 2.0) for w in m.omega]}
    return out
