"""`micro-osc-sim plot BAG`: figures like the paper's Fig. 9 (end-effector motion seen by the
laser) and Fig. 11 (sphere motion), drawn from any bag's topics (no simulator involved).

Fig. 9: /laser/displacement at its full sample rate (sample k of a message at stamp + k·period),
whole run and a zoom of ±1 ms around the first /stage/approach. Fig. 11: /object/state —
sphere displacement y_o − y_o(0), gaps g_eo and g_os, the largest substrate compression per
message interval, and the interface states. Axes in µm, nm, ms.

The bag is read twice, streaming (``reader.iter_bag``): its approaches first, then the laser
and object/state messages one at a time, none kept. The whole-run laser curve is a
``trace.LaserTrace`` (every sample of a short bag, the min/max envelope of a long one: the
same picture in bounded memory); the zoom has every sample of its 2 ms; the object/state
columns are kept as arrays of doubles (8 per message: 64 kB per simulated second at 1 kHz).
"""

from __future__ import annotations

import math
import sys
from array import array
from pathlib import Path

import numpy as np

from micro_osc_sim.errors import escaped
from micro_osc_sim.files import refuse, savefig
from micro_osc_sim.record.reader import iter_bag, read_bag


def _stamp(m) -> float:
    st = m.msg.header.stamp
    return st.sec + st.nanosec * 1e-9


def laser_series(bag) -> tuple[np.ndarray, np.ndarray]:
    """(t s, displacement m) of every laser sample in the bag."""
    ts, ds = [], []
    for m in bag.topic("/laser/displacement"):
        d = np.asarray(m.msg.displacement, dtype=float)
        ts.append(_stamp(m) + np.arange(len(d)) * m.msg.sample_period)
        ds.append(d)
    if not ts:
        return np.empty(0), np.empty(0)
    return np.concatenate(ts), np.concatenate(ds)


OBJECT_KEYS = ("position", "velocity", "endeffector_gap", "substrate_gap",
               "max_substrate_compression", "endeffector_interface", "substrate_interface",
               "force")


def object_series(bag) -> dict[str, np.ndarray]:
    """Columns of /object/state: t (s) and every numeric field (SI)."""
    ms = bag.topic("/object/state")
    out = {"t": np.array([_stamp(m) for m in ms])}
    for k in OBJECT_KEYS:
        out[k] = np.array([float(getattr(m.msg, k)) for m in ms])
    return out


ZOOM = 1e-3  # s either side of the first approach


OBJECT_BATCH = 4096  # object/state messages buffered before they enter the traces


#: A planar bag's /object/state columns: the sphere in the plane and each contact's gap and
#: interface state (``<contact>_gap``, ``<contact>_interface``; NaN where a message lacks it).
PLANAR_CONTACTS = ("eo", "sf", "os")
PLANAR_KEYS = ("position_y", "position_z", "angle",
               *(f"{c}_{f}" for c in PLANAR_CONTACTS for f in ("gap", "interface")))


def planar_value(msg, key: str) -> float:
    """ObjectState field ``key`` of PLANAR_KEYS (a contact's from ``msg.contacts``)."""
    name, _, field = key.partition("_")
    if name in PLANAR_CONTACTS:
        for c in msg.contacts:
            if c.name == name:
                return float(getattr(c, field))
        return math.nan
    return float(getattr(msg, key))


class ObjectColumns:
    """The /object/state columns of a bag of any length in bounded memory: one
    ``trace.LaserTrace`` per field (every message of a short bag, the min/max envelope of a
    long one), fed in batches; ``first`` keeps each field's first value, ``n`` the count.
    keys/value: the fields and how to read one (OBJECT_KEYS; a planar bag's PLANAR_KEYS)."""

    def __init__(self, keys=OBJECT_KEYS, value=None):
        from micro_osc_sim.trace import LaserTrace

        self.keys = tuple(keys)
        self._value = value or (lambda msg, k: float(getattr(msg, k)))
        self.traces = {k: LaserTrace() for k in self.keys}
        self.first: dict[str, float] = {}
        self.n = 0
        self._buf = {k: array("d") for k in ("t", *self.keys)}

    def add(self, t: float, msg) -> None:
        self._buf["t"].append(t)
        for k in self.keys:
            self._buf[k].append(self._value(msg, k))
        self.n += 1
        if len(self._buf["t"]) >= OBJECT_BATCH:
            self._flush()

    def _flush(self) -> None:
        if not len(self._buf["t"]):
            return
        t = np.frombuffer(self._buf["t"], dtype=float).copy()
        for k in self.keys:
            v = np.frombuffer(self._buf[k], dtype=float).copy()
            self.first.setdefault(k, float(v[0]))
            self.traces[k].add(t, v)
        self._buf = {k: array("d") for k in ("t", *self.keys)}

    def series(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(t s, value SI) of field ``key`` to draw."""
        self._flush()
        return self.traces[key].series()


def _stream(path: Path, first_approach: float | None, planar: bool = False):
    """One streaming pass over the laser and object/state messages: (LaserTrace, zoom
    (t, d) within ±ZOOM of first_approach, ObjectColumns, laser message count); planar:
    the object columns are PLANAR_KEYS."""
    from micro_osc_sim.trace import LaserTrace

    trace = LaserTrace()
    zt, zd = [], []
    cols = ObjectColumns(PLANAR_KEYS, planar_value) if planar else ObjectColumns()
    n_laser = 0
    _, messages = iter_bag(path, topics=["/laser/displacement", "/object/state"])
    for m in messages:
        if m.msg is None:
            continue
        if m.topic == "/laser/displacement":
            n_laser += 1
            d = np.asarray(m.msg.displacement, dtype=float)
            t = _stamp(m) + np.arange(len(d)) * m.msg.sample_period
            trace.add(t, d)
            if first_approach is not None and len(t):
                sel = (t > first_approach - ZOOM) & (t < first_approach + ZOOM)
                if sel.any():
                    zt.append(t[sel])
                    zd.append(d[sel])
        else:
            cols.add(_stamp(m), m.msg)
    zoom = (np.concatenate(zt), np.concatenate(zd)) if zt else (np.empty(0), np.empty(0))
    return trace, zoom, cols, n_laser


def _planar_panels(axes, o: ObjectColumns, name: str) -> None:
    """A planar bag's sphere figure: its centre (y, z) from the start, each contact's gap and
    interface state (eo pushing finger, sf support finger, os substrate)."""
    for key, label in (("position_y", "y_o − y_o(0)"), ("position_z", "z_o − z_o(0)")):
        t, v = o.series(key)
        axes[0].plot(t * 1e3, (v - o.first[key]) * 1e6, lw=0.8, label=label)
    axes[0].set_ylabel("sphere centre (µm)")
    axes[0].legend(fontsize=7)
    axes[0].set_title(f"{name}: the sphere in the plane (ground truth, {o.n} object/state "
                      "messages; y positive towards the substrate)", fontsize=9)
    for k, c in enumerate(PLANAR_CONTACTS):
        t, g = o.series(f"{c}_gap")
        if np.all(np.isnan(g)):
            continue
        axes[1].plot(t * 1e3, np.clip(g, -1e-6, 1e-6) * 1e9, lw=0.8, label=f"g_{c}")
        t, st = o.series(f"{c}_interface")
        axes[2].step(t * 1e3, st + 0.05 * k, where="post", label=c)
    axes[1].set_ylabel("gap (nm, clipped at ±1 µm)")
    axes[1].legend(fontsize=7, loc="lower left")
    axes[2].set_yticks([0, 1, 2], ["FLYING", "DIVING", "CONTACT"])
    axes[2].legend(fontsize=7)


def plot_bag(path: str | Path, out_dir: str | Path | None = None,
             force: bool = False) -> list[Path]:
    """Write <bag stem>_fig9_laser.png and <bag stem>_fig11_sphere.png; return their paths
    (a planar bag's second figure: the sphere in the plane and its three contacts).

    Never over an existing file or through a symlink unless ``force`` (``files.savefig``);
    both names are checked before the bag is read."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from micro_osc_sim.errors import BagError, InputError

    path = Path(path)
    out = Path(out_dir) if out_dir is not None else path.parent
    targets = [out / f"{path.stem}_fig9_laser.png", out / f"{path.stem}_fig11_sphere.png"]
    if not force:
        for t in targets:
            refuse(t, "--force")
    bag = read_bag(path, topics=["/stage/approach"])  # and the metadata, the problems
    for line in bag.problems():
        print(f"warning: {line}; plotting the rest", file=sys.stderr)
    approaches = [_stamp(m) for m in bag.topic("/stage/approach")]
    trace, (zt, zd), o, n_laser = _stream(path, approaches[0] if approaches else None,
                                          bool(bag.planar))
    if not n_laser and not o.n:
        raise BagError(f"{path}: nothing to plot (no /laser/displacement or /object/state "
                       f"messages)")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    name = escaped(bag.info.get("scene_name", path.stem))
    t, d = trace.series()
    paths = []

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), dpi=110)
    axes[0].plot(t * 1e3, d * 1e6, lw=0.5)
    axes[0].set_title(f"{name}: laser displacement (end-effector motion, relative)", fontsize=9)
    if approaches:
        ta = approaches[0]
        axes[1].plot(zt * 1e3, zd * 1e6, lw=0.7, marker=".", ms=2)
        axes[1].set_title(f"zoom: ±1 ms around the approach at {ta * 1e3:.4g} ms", fontsize=9)
    else:
        axes[1].set_visible(False)
    for ax in axes:
        for ta in approaches:
            ax.axvline(ta * 1e3, color="k", ls=":", lw=0.8)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel("laser (µm)")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(targets[0])
    try:
        savefig(fig, paths[-1], force)
    finally:
        plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True, dpi=110)
    if o.n and bag.planar:
        _planar_panels(axes, o, name)
    elif o.n:
        def ms(key):  # (t ms, value) of one field: every message, or its envelope
            t, v = o.series(key)
            return t * 1e3, v

        tm, pos = ms("position")
        axes[0].plot(tm, (pos - o.first["position"]) * 1e9, lw=0.8, marker=".", ms=3)
        axes[0].set_ylabel("y_o − y_o(0) (nm)")
        env = "" if o.traces["position"].exact_samples else ", drawn as their envelope"
        axes[0].set_title(f"{name}: sphere motion (ground truth, {o.n} object/state "
                          f"messages{env}; y positive towards the substrate)", fontsize=9)
        t_eo, g_eo = ms("endeffector_gap")
        axes[1].plot(t_eo, np.clip(g_eo, -1e-6, 1e-6) * 1e9, lw=0.8,
                     label="g_eo (end-effector/sphere)")
        t_os, g_os = ms("substrate_gap")
        axes[1].plot(t_os, g_os * 1e9, lw=0.8, label="g_os (sphere/substrate)")
        t_c, comp = ms("max_substrate_compression")
        axes[1].step(t_c, -comp * 1e9, where="pre", lw=0.8,
                     label="−max compression per interval")
        axes[1].set_ylabel("gap (nm)")
        axes[1].legend(fontsize=7, loc="lower left")
        axes[2].step(*ms("endeffector_interface"), where="post", label="end-effector/sphere")
        t_s, s_os = ms("substrate_interface")
        axes[2].step(t_s, s_os + 0.05, where="post", label="sphere/substrate")
        axes[2].set_yticks([0, 1, 2], ["FLYING", "DIVING", "CONTACT"])
        axes[2].legend(fontsize=7)
    for ax in axes:
        for ta in approaches:
            ax.axvline(ta * 1e3, color="k", ls=":", lw=0.8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (ms)")
    fig.tight_layout()
    paths.append(targets[1])
    try:
        savefig(fig, paths[-1], force)
    finally:
        plt.close(fig)
    return paths
