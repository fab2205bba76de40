"""Contact events seen in a sequence of frames: collisions begun, contact durations, binary contacts.

A contact (a pair of particle ids in overlap) *begins* between two frames when it is in the later
one and not in the earlier one, and *ends* when the reverse holds. Its start and end are placed
half-way between the two frames, so its duration is measured to ±Δt_frame (unbiased on average).
It is *binary* when, in every frame that saw it, neither partner touched a third particle.

This resolves the events only when consecutive frames are much closer than the contact time:
an interval Δt_frame > t_c / :data:`FRAMES_PER_CONTACT` is not used (no rates or durations from
it, and contacts alive across it are not timed); the summary says how many intervals were resolved.
Contacts shorter than Δt_frame can still be missed entirely (they begin and end between frames).
"""

from __future__ import annotations

import math

import numpy as np

#: Frames needed per contact time t_c for an interval to resolve contact starts and ends.
FRAMES_PER_CONTACT = 5.0
#: Relative slack of that bound: frames exactly t_c/5 apart (every 10 steps at Δt = t_c/50) have time
#: differences that scatter by a few ulps of t around t_c/5, and must all count as resolved.
INTERVAL_RTOL = 1e-9


class ContactEvents:
    """Follows the contacts from frame to frame (memory: the contacts of one frame).

    Parameters
    ----------
    t_c : float [s]
        Binary contact time of the contact law.
    """

    def __init__(self, t_c: float):
        self.t_c = float(t_c)
        self.keys = np.zeros(0, dtype=np.int64)  # sorted pair keys of the last frame's contacts (:meth:`_keys`)
        self.ids = None
        self.start = np.zeros(0)  # estimated start time [s] (NaN: not seen starting)
        self.binary = np.zeros(0, dtype=bool)
        self.t = None
        self.intervals = 0
        self.resolved = 0
        self.max_dt = 0.0
        self.n = 0
        #: per frame, the totals of the interval it ends (begun, ended, ended binary, Σ duration [s], Σ binary
        #: duration [s]) and that interval's length [s] (None: the first frame, or an interval that does not
        #: resolve the events)
        self.per_frame: list = []

    @staticmethod
    def _keys(n: int, pairs: np.ndarray) -> np.ndarray:
        """One int64 per pair, i_lo n + i_hi of its particle indices (id order): distinct pairs give distinct
        keys for any ids, and the same pair the same key in every frame, whose particles are the same."""
        a, b = pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
        return np.minimum(a, b) * np.int64(n) + np.maximum(a, b)

    def frame(self, t: float, ids: np.ndarray, pairs: np.ndarray) -> dict:
        """Add the frame at time t [s] (particle ids, the same in every frame; contact pairs as indices); returns
        this interval's ``collision_rate`` [1/s], ``binary_fraction``, ``mean_contact_duration`` [s] (absent if
        unresolved)."""
        n = ids.size
        if self.ids is None:
            self.ids = ids.copy()
        elif not np.array_equal(ids, self.ids):
            raise ValueError("contact events: the particles (ids in order) must be the same in every frame")
        keys = self._keys(n, pairs)
        order = np.argsort(keys, kind="stable")
        keys = keys[order]
        ncon = np.bincount(pairs.ravel(), minlength=n)
        alone = (ncon[pairs[order, 0]] == 1) & (ncon[pairs[order, 1]] == 1)
        out: dict = {}
        self.n = n
        self.per_frame.append(None)
        if self.t is None:
            start = np.full(keys.size, math.nan)
            binary = alone
        else:
            dt = t - self.t
            self.intervals += 1
            self.max_dt = max(self.max_dt, dt)
            ok = 0.0 < dt <= self.t_c / FRAMES_PER_CONTACT * (1.0 + INTERVAL_RTOL)
            old = np.isin(keys, self.keys, assume_unique=True)
            gone = ~np.isin(self.keys, keys, assume_unique=True)
            mid = self.t + 0.5 * dt
            start = np.full(keys.size, mid if ok else math.nan)
            binary = alone.copy()
            pos = np.searchsorted(self.keys, keys[old])
            start[old] = self.start[pos]
            binary[old] &= self.binary[pos]
            if ok:
                self.resolved += 1
                dur = mid - self.start[gone]
                timed = np.isfinite(dur)
                bgone = self.binary[gone] & timed
                ev = np.array([float(np.count_nonzero(~old)), float(np.count_nonzero(timed)),
                               float(np.count_nonzero(bgone)), float(np.sum(dur[timed])),
                               float(np.sum(dur[bgone]))])
                self.per_frame[-1] = (ev, dt)
                out["collision_rate"] = ev[0] / (n * dt)
                out["binary_fraction"] = ev[2] / ev[1] if ev[1] else math.nan
                out["mean_contact_duration"] = ev[3] / ev[1] if ev[1] else math.nan
        self.keys, self.start, self.binary, self.t = keys, start, binary, t
        return out

    def summary(self, window=None) -> dict:
        """Totals over the intervals that end at the frames of ``window`` (a boolean mask over the frames given;
        None: all of them), and the statement of what the frames could resolve. As a built-in run's ``events``
        block: the contacts begun and ended in those intervals, the collision rate begun/(N Σ Δt) over the
        resolved ones."""
        window = np.ones(len(self.per_frame), dtype=bool) if window is None else np.asarray(window, dtype=bool)
        used = [r for r, w in zip(self.per_frame, window) if w and r is not None]
        tot = np.sum([r[0] for r in used], axis=0) if used else np.zeros(5)
        span = float(sum(r[1] for r in used))
        begun, ended, ended_b, dsum, dbsum = tot
        n_resolved = len(used)
        resolved = n_resolved > 0
        intervals = int(np.count_nonzero(window[1:])) if window.size > 1 else 0
        out = {
            "resolved_intervals": n_resolved, "intervals": intervals,
            "largest_frame_interval_over_tc": self.max_dt / self.t_c if self.t_c > 0 else math.nan,
            "criterion": f"an interval resolves contact starts and ends when it is at most t_c/{FRAMES_PER_CONTACT:g}",
        }
        if resolved:
            out.update({
                "begun": begun, "ended": ended, "ended_binary": ended_b,
                "collision_rate": begun / (self.n * span) if span > 0 else math.nan,
                "binary_fraction": ended_b / ended if ended else math.nan,
                "mean_contact_duration": dsum / ended if ended else math.nan,
                "mean_binary_contact_duration": dbsum / ended_b if ended_b else math.nan,
            })
            out["statement"] = (f"collision rates and contact durations from {n_resolved} of {intervals} frame "
                                "intervals of the window; contacts shorter than one frame interval can be missed")
        elif intervals == 0:
            out["statement"] = "no collision rate or contact duration: the window holds no interval between frames"
        else:
            out["statement"] = (f"no collision rate or contact duration: the frames are up to "
                                f"{out['largest_frame_interval_over_tc']:.3g} t_c apart, more than "
                                f"t_c/{FRAMES_PER_CONTACT:g}, too far apart to see contacts begin and end")
        return out
