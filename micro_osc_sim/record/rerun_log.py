"""Stream a run to rerun (rerun-sdk 0.41): time series, the beam's deflected shape, a blueprint.

Modes: ``off``, ``save:PATH.rrd`` (headless file), ``spawn`` (start a viewer),
``connect[:ADDR]`` (a running viewer, default rerun+http://127.0.0.1:9876/proxy). The SDK
batches and sends on its own thread, so logging never waits for a viewer; with no viewer
present ``connect`` keeps the data in the SDK's buffer, ``close`` waits CLOSE_WAIT s for one
and drops it (docs/recording.md has the measured overhead).

Timeline ``sim_time`` (simulation time). Entity paths (units in the last path part):
  laser/displacement_um    laser reading, µm          beam/y_b_um      end-effector at x_c, µm
  sphere/y_o_um            sphere centre y_o, µm      sphere/v_o_mm_s  sphere velocity, mm/s
  gaps/g_eo_nm, gaps/g_os_nm   solid gaps, nm
  forces/F_eo_uN, forces/F_os_uN   interface forces on the upper bodies, µN
  states/s_eo, states/s_os  interface states (0 FLYING, 1 DIVING, 2 CONTACT)
  shape/beam, shape/sphere, shape/substrate  2D view, x along the beam (mm) and y (mm, down
      positive as in the scene) with vertical displacements × ``exaggeration``
  shape/info               text: the exaggeration factor and the time

A planar scene (``[plane]``, Fig. 1's pick and place; ``PlanarRerunLogger``) has its own set:
  laser/displacement_um    laser reading, µm (what the VL10 sees of the pushing finger)
  sphere/z_um, sphere/y_um, sphere/theta_deg   the sphere's centre (µm) and rotation θ (°)
  gaps/g_<c>_nm, forces/F_<c>_uN, friction/Ft_<c>_uN, states/s_<c>   per contact c (eo, sf,
      os): solid gap, normal force (attracts +), friction force, state (0 FLYING, 1 DIVING,
      2 CONTACT)
  plane/substrate (static), plane/sphere, plane/pusher, plane/support, plane/contacts
      the plane (z, y) to scale in µm, y downwards as in the scene (rerun's 2D view draws +y
      down, so the substrate is at the bottom), one frame every FRAME_PERIOD s of simulation
      time: the sphere's outline with a radius marking θ, each finger's cross-section, each
      contact's point coloured and labelled by its state
  plane/info               text: what the view shows
"""

from __future__ import annotations

import math
import sys

import numpy as np

DEFAULT_ADDR = "rerun+http://127.0.0.1:9876/proxy"
SHAPE_POINTS = 81
CLOSE_WAIT = 1.0  # s to wait for a viewer at the end of a run
SEND_BATCH = 2000  # laser-rate samples per send_columns batch (20 ms at 1e5 Hz)
SERIES = (
    ("laser/displacement_um", "laser", 1e6),
    ("beam/y_b_um", "y_b", 1e6),
    ("sphere/y_o_um", "y_o", 1e6),
    ("sphere/v_o_mm_s", "v_o", 1e3),
    ("gaps/g_eo_nm", "g_eo", 1e9),
    ("gaps/g_os_nm", "g_os", 1e9),
    ("forces/F_eo_uN", "F_eo", 1e6),
    ("forces/F_os_uN", "F_os", 1e6),
    ("states/s_eo", "s_eo", 1.0),
    ("states/s_os", "s_os", 1.0),
)
ENTITY_PATHS = tuple(p for p, _, _ in SERIES) + ("shape/beam", "shape/sphere",
                                                   "shape/substrate", "shape/info")
FRAME_PERIOD = 1e-3  # s of simulation time between two frames of the planar view
PLANE_PATHS = ("plane/substrate", "plane/sphere", "plane/pusher", "plane/support",
               "plane/contacts", "plane/info")
STATE_COLOURS = {0: (150, 150, 150), 1: (240, 160, 30), 2: (220, 40, 40)}
FINGER_COLOURS = {"pusher": (200, 120, 40), "support": (130, 90, 200)}


def parse_mode(text: str) -> tuple[str, str | None]:
    """'off' | 'save:PATH' | 'spawn' | 'connect[:ADDR]' -> (mode, argument); ValueError else."""
    if text in ("off", "spawn", "connect"):
        return text, (DEFAULT_ADDR if text == "connect" else None)
    if text.startswith("save:") and len(text) > 5:
        return "save", text[5:]
    if text.startswith("connect:") and len(text) > 8:
        addr = text[8:]
        if "://" not in addr:
            addr = f"rerun+http://{addr}/proxy"
        return "connect", addr
    raise ValueError(f"--rerun {text!r}: use off, save:PATH.rrd, spawn or connect[:ADDR]")


def _layout(series, spatial_name: str, origin: str):
    """The layout both views share: the time series (rerun views) stacked on the left, the
    2D scene at ``origin`` with its info text below it on the right."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*series),
            rrb.Vertical(
                rrb.Spatial2DView(name=spatial_name, origin=origin),
                rrb.TextDocumentView(name="info", origin=f"{origin}/info"),
                row_shares=[4, 1],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed"),
    )


def blueprint():
    """The default layout: time series on the left, the beam's shape on the right."""
    import rerun.blueprint as rrb

    return _layout([
        rrb.TimeSeriesView(name="laser & end-effector (µm)", contents=["/laser/**", "/beam/**"]),
        rrb.TimeSeriesView(name="sphere y_o (µm)", contents=["/sphere/y_o_um"]),
        rrb.TimeSeriesView(name="gaps (nm)", origin="/gaps"),
        rrb.TimeSeriesView(name="forces (µN)", origin="/forces"),
        rrb.TimeSeriesView(name="interface states", origin="/states"),
    ], "beam, sphere, substrate", "/shape")


class RerunLogger:
    """Log Samples blocks and BeamShape records (``samples.BeamShape``, the beam's shape at
    ``shape_x``) to one rerun recording; never reads the Simulator."""

    def __init__(self, mode: str, arg: str | None, scene, exaggeration: float | None = None,
                 recording_id: str | None = None):
        """Open the sink; exaggeration (-) of vertical displacements in the shape view."""
        import rerun as rr

        self.rr = rr
        self.scene = scene
        self._open(mode, arg, blueprint(), recording_id)
        amp = scene.piezo.calibration_amplitude * max(scene.drive.amplitude, 1e-9) / \
            scene.piezo.calibration_voltage
        # Free amplitude -> ~5 % of the beam length on screen.
        self.exaggeration = exaggeration or 10 ** round(math.log10(0.05 * scene.beam.length / amp))
        self._pending: list = []  # Samples blocks not yet sent
        self._n_pending = 0
        # Positions (m from the clamp) of the shape view: the session's shape_x.
        self.shape_x = np.linspace(0.0, scene.beam.length, SHAPE_POINTS)
        self._static_logged = False

    def _open(self, mode: str, arg: str | None, bp, recording_id: str | None) -> None:
        rr = self.rr
        self.mode, self.arg = mode, arg
        rec = rr.RecordingStream("micro_osc_sim", recording_id=recording_id)
        if mode == "save":
            rec.save(arg, default_blueprint=bp)
        elif mode == "spawn":
            rec.spawn(default_blueprint=bp)
        elif mode == "connect":
            rec.connect_grpc(arg, default_blueprint=bp)
        else:
            raise ValueError(f"rerun mode {mode!r}")
        self.rec = rec

    def log_chunk(self, s, shape) -> None:
        """Time series of Samples ``s`` (sent in batches of >= SEND_BATCH samples: each
        send_columns call costs ~0.1 ms whatever its size) and the BeamShape ``shape`` (at the
        end of the step; None: no shape)."""
        if len(s):
            self._pending.append(s)
            self._n_pending += len(s)
        if self._n_pending >= SEND_BATCH:
            self._send_series()
        if shape is not None:
            self._log_shape(shape)

    def _send_series(self) -> None:
        rr = self.rr
        if not self._pending:
            return
        t = np.concatenate([b.t for b in self._pending])
        times = rr.TimeColumn("sim_time", duration=t)
        for path, col, scale in SERIES:
            vals = np.concatenate([np.asarray(getattr(b, col), dtype=float)
                                   for b in self._pending]) * scale
            self.rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=vals))
        self._pending, self._n_pending = [], 0

    def _log_shape(self, shape) -> None:
        """Beam w(x) = φ(x)·q + R(x)·z (m) of a BeamShape, on the stage's y; sphere; substrate."""
        rr = self.rr
        sc = self.scene
        E = self.exaggeration
        self.rec.set_time("sim_time", duration=shape.t)
        u_y = shape.stage_position[1]
        mm = 1e3
        beam = np.column_stack([shape.x * mm, (u_y + shape.w) * E * mm])
        self.rec.log("shape/beam", rr.LineStrips2D([beam], colors=[(200, 120, 40)],
                                                    labels=[f"beam (displacement ×{E:g})"]))
        if sc.sphere.present and math.isfinite(shape.y_o):
            r0 = sc.sphere.radius
            y_rest = shape.y_rest if math.isfinite(shape.y_rest) else shape.y_o
            # To scale: the sphere's radius and rest position; its displacement × E.
            yc = y_rest + (shape.y_o - y_rest) * E
            ang = np.linspace(0, 2 * np.pi, 49)
            circ = np.column_stack([(shape.x_c + r0 * np.cos(ang)) * mm,
                                    (yc + r0 * np.sin(ang)) * mm])
            self.rec.log("shape/sphere", rr.LineStrips2D([circ], colors=[(60, 140, 220)]))
            if not self._static_logged:
                y_s = sc.y_s
                self.rec.log("shape/substrate", rr.LineStrips2D(
                    [[[0.9 * sc.beam.length * mm, y_s * mm],
                      [1.02 * sc.beam.length * mm, y_s * mm]]], colors=[(120, 120, 120)]),
                    static=True)
        if not self._static_logged:
            self.rec.log("shape/info", rr.TextDocument(
                f"Vertical displacements of the beam and the sphere are exaggerated "
                f"×{E:g}; lengths along the beam, the sphere radius and the substrate are to "
                f"scale (mm).", media_type="text/markdown"), static=True)
            self._static_logged = True

    def close(self) -> None:
        """Send what is batched; for save: wait until the .rrd is complete. A viewer that is
        not there (connect/spawn) is waited for at most CLOSE_WAIT s, then the data is dropped."""
        self._send_series()
        wait = 60.0 if self.mode == "save" else CLOSE_WAIT
        try:
            self.rec.flush(timeout_sec=wait)
        except Exception as e:  # noqa: BLE001 - a missing viewer must not fail the run
            print(f"warning: rerun {self.mode} {self.arg or ''}: {e}; not all data was sent",
                  file=sys.stderr)
            # The SDK's exit hook still waits up to 5 s for a last connection attempt.
            return
        if self.mode == "save":
            self.rec.disconnect()


# ---------------------------------------------------------------------- planar scenes
def planar_blueprint(contacts):
    """The planar layout: time series on the left, the plane on the right."""
    import rerun.blueprint as rrb

    return _layout([
        rrb.TimeSeriesView(name="laser (µm)", origin="/laser"),
        rrb.TimeSeriesView(name="sphere z, y (µm)", contents=["/sphere/z_um", "/sphere/y_um"]),
        rrb.TimeSeriesView(name="sphere θ (°)", contents=["/sphere/theta_deg"]),
        rrb.TimeSeriesView(name="gaps (nm)", origin="/gaps"),
        rrb.TimeSeriesView(name="normal and friction forces (µN)",
                           contents=["/forces/**", "/friction/**"]),
        rrb.TimeSeriesView(name=f"contact states ({', '.join(contacts)})", origin="/states"),
    ], "plane (z, y down; µm)", "/plane")


class PlanarRerunLogger(RerunLogger):
    """Log PlanarSamples blocks (``planar.session.PlanarSamples``: the sphere's z, y, θ, every
    contact's columns, each finger's deflected contact point) of a planar scene to one rerun
    recording: the time series at every sample, the plane (module docstring) at the first
    sample at or after each multiple of ``frame_period`` s. Never reads the simulator."""

    def __init__(self, mode: str, arg: str | None, scene, recording_id: str | None = None,
                 frame_period: float = FRAME_PERIOD):
        import rerun as rr

        self.rr = rr
        self.scene = scene
        self.sections = scene.finger_sections()  # {finger: (half_z, half_y) m}
        self.contacts = ("eo", "sf", "os") if scene.support is not None else ("eo", "os")
        self._open(mode, arg, planar_blueprint(self.contacts), recording_id)
        self.shape_x = None  # no beam shape: the session returns none
        self.frame_period = float(frame_period)
        self._next_k = 0  # index of the next frame time
        self.frames = 0
        self._pending, self._n_pending = [], 0
        self._static()

    def _static(self) -> None:
        rr, sc = self.rr, self.scene
        um = 1e6
        r0 = sc.sphere.radius
        zs = [sc.sphere.z or 0.0, sc.stage.position[2]]
        if sc.support is not None:
            zs.append(sc.support.position[2])
        half = max(h[0] for h in self.sections.values())
        z0, z1 = min(zs) - half - r0, max(zs) + half + r0
        self.rec.log("plane/substrate", rr.LineStrips2D(
            [[[z0 * um, sc.y_s * um], [z1 * um, sc.y_s * um]]], colors=[(120, 120, 120)],
            labels=["substrate"]), static=True)
        self.rec.log("plane/info", rr.TextDocument(
            "The plane of Fig. 1 to scale, in µm: z to the right, y **downwards** as in the "
            "scene (the substrate, grey, at y = y_s is at the bottom). The sphere's outline "
            "with a radius marking its rotation θ (at θ = 0 it points to +z; θ turns from +z "
            "towards +y); the pushing finger (orange) and the support finger (purple) as their "
            "cross-sections, from their deflected contact points (centre z, underside y); each "
            "contact's point coloured by its state: grey FLYING, orange DIVING, red CONTACT. "
            f"One frame every {self.frame_period * 1e3:g} ms of simulation time; gaps of nm to "
            "µm are seen by zooming in (or in the gap series).",
            media_type="text/markdown"), static=True)

    def log_chunk(self, s, shape=None) -> None:
        """Time series of PlanarSamples ``s`` (batched as RerunLogger's) and the plane's frames
        whose times fall in it; a block without the planar columns (an empty one) is skipped."""
        if not len(s) or getattr(s, "z_o", None) is None:
            return
        self._pending.append(s)
        self._n_pending += len(s)
        if self._n_pending >= SEND_BATCH:
            self._send_series()
        P = self.frame_period
        t = np.asarray(s.t, dtype=float)
        while True:
            i = int(np.searchsorted(t, (self._next_k - 1e-6) * P, side="left"))
            if i >= len(t):
                break
            self._frame(s, i)
            self._next_k = int(math.floor(t[i] / P + 1e-6)) + 1

    def _send_series(self) -> None:
        rr = self.rr
        if not self._pending:
            return
        blocks = self._pending
        self._pending, self._n_pending = [], 0
        cat = lambda f: np.concatenate([np.asarray(getattr(b, f), dtype=float)  # noqa: E731
                                        for b in blocks])
        times = [rr.TimeColumn("sim_time", duration=cat("t"))]
        names = blocks[0].names
        contact = np.concatenate([b.contact for b in blocks])
        series = [("laser/displacement_um", cat("laser") * 1e6),
                  ("sphere/z_um", cat("z_o") * 1e6), ("sphere/y_um", cat("y_o") * 1e6),
                  ("sphere/theta_deg", np.degrees(cat("theta")))]
        for k, c in enumerate(names):
            series += [(f"gaps/g_{c}_nm", contact[:, k, 0] * 1e9),
                       (f"states/s_{c}", contact[:, k, 1]),
                       (f"forces/F_{c}_uN", contact[:, k, 2] * 1e6),
                       (f"friction/Ft_{c}_uN", contact[:, k, 3] * 1e6)]
        for path, vals in series:
            self.rec.send_columns(path, indexes=times, columns=rr.Scalars.columns(scalars=vals))

    def _frame(self, s, i: int) -> None:
        """The plane at sample i of s."""
        from micro_osc_sim.interfaces.states import STATE_NAMES

        rr, rec, um = self.rr, self.rec, 1e6
        sc = self.scene
        rec.set_time("sim_time", duration=float(s.t[i]))
        zc, yc, th = float(s.z_o[i]), float(s.y_o[i]), float(s.theta[i])
        r0 = sc.sphere.radius
        ang = np.linspace(0.0, 2.0 * np.pi, 73)
        circ = np.column_stack([zc + r0 * np.cos(ang), yc + r0 * np.sin(ang)]) * um
        mark = np.array([[zc, yc], [zc + r0 * math.cos(th), yc + r0 * math.sin(th)]]) * um
        rec.log("plane/sphere", rr.LineStrips2D([circ, mark], colors=[(60, 140, 220)] * 2,
                                                labels=["sphere", f"θ = {math.degrees(th):.3g}°"]))
        boxes = {}
        for j, f in enumerate(s.finger_names):
            hz, hy = self.sections[f]
            fz, fy = float(s.fingers[i, j, 0]), float(s.fingers[i, j, 1])
            boxes[f] = (fz, fy - hy, hz, hy)  # centre half_y above the underside
            rec.log(f"plane/{f}", rr.Boxes2D(
                centers=[[fz * um, (fy - hy) * um]], half_sizes=[[hz * um, hy * um]],
                colors=[FINGER_COLOURS.get(f, (200, 200, 200))],
                labels=[f"{f} finger"]))
        owner = {"eo": "pusher", "sf": "support"}
        pts, cols, labels = [], [], []
        for k, c in enumerate(s.names):
            st = int(s.contact[i, k, 1])
            if c == "os":
                p = (zc, sc.y_s)
            elif owner.get(c) in boxes:  # the point of the cross-section nearest the centre
                bz, by, hz, hy = boxes[owner[c]]
                p = (min(max(zc, bz - hz), bz + hz), min(max(yc, by - hy), by + hy))
            else:
                continue
            pts.append([p[0] * um, p[1] * um])
            cols.append(STATE_COLOURS.get(st, (0, 0, 0)))
            labels.append(f"{c} {STATE_NAMES[st] if 0 <= st < len(STATE_NAMES) else st}")
        rec.log("plane/contacts", rr.Points2D(pts, colors=cols, labels=labels, radii=[-4.0]))
        self.frames += 1


def make_logger(mode: str, arg: str | None, scene, **kw) -> RerunLogger:
    """The logger for ``scene``: ``PlanarRerunLogger`` for a planar scene, else RerunLogger."""
    if getattr(scene, "plane", None) is not None:
        return PlanarRerunLogger(mode, arg, scene, **kw)
    return RerunLogger(mode, arg, scene, **kw)
