"""Errors of measured quantities and the three-way verdict of a claim.

Every number a claim judges is a function of DEM averages: a block mean of one run's steady window, a
ratio of two runs, a model evaluated at the DEM-measured state and divided by a DEM value, an RMS over
several runs, a curve averaged over seeds. Its standard error comes from one rule, the delete-one
jackknife (Efron & Tibshirani, *An Introduction to the Bootstrap*, ch. 11):

* a :class:`Sample` is one independent piece of data: one DEM run split into ``B`` consecutive time
  blocks, or a set of independent seeds. It holds the means of its columns over all the data
  (``Sample.full``) and the ``B`` leave-one-out means (``Sample.reps``);
* :func:`derive` evaluates any function ``fn(*means)`` of the samples' means and its standard error

  .. math:: \\sigma^2 = \\sum_s \\frac{B_s-1}{B_s}\\sum_{r=1}^{B_s}\\bigl(f_{s,r}-\\bar f_{s,\\cdot}\\bigr)^2,

  where :math:`f_{s,r}` is ``fn`` with sample ``s`` replaced by its ``r``-th leave-one-out replica and
  the others at their full means. Independent samples add in quadrature; the columns of one sample
  (T_k, T_e, p of the same run) keep their correlation, and a model evaluated at the measured T_k
  carries T_k's error. For a plain mean over equal blocks σ is exactly s(block means)/√B, the usual
  block-average standard error.

:func:`judge` turns a value, its error and a threshold into one of three verdicts: :data:`HOLDS`,
:data:`FAILS`, or :data:`UNDECIDED` when the threshold lies within two standard errors of the value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

HOLDS, FAILS, UNDECIDED, UNTESTED = "holds", "does not hold", "undecided", "not measured"
VERDICTS = (HOLDS, FAILS, UNDECIDED, UNTESTED)

#: a claim is undecided when its threshold lies within this many standard errors of the value
UNDECIDED_SE = 2.0

N_BLOCKS = 8

#: the errors a criterion can use: each claim row names one by its short label; :data:`ERROR_KINDS`
#: holds what each label means (the report prints it as a legend)
ERR_BLOCKS = "DEM block SE"
ERR_JACKKNIFE = "jackknife, DEM time blocks"
ERR_RATIO = "propagated, ratio of DEM runs"
ERR_SEEDS = "jackknife, seeds"
ERR_NONE_MODELS = "none: models only"
ERR_NONE_QUOTED = "none: quoted DEM value"
ERR_COUNT = "none: a count at 2 SE"
ERROR_KINDS = {
    ERR_BLOCKS: f"standard error of the DEM block average ({N_BLOCKS} consecutive blocks of the steady window)",
    ERR_JACKKNIFE: (f"jackknife standard error over the {N_BLOCKS} time blocks of each DEM run, independent runs in "
                    "quadrature: carries the error of the DEM value and of the measured state the model is fed"),
    ERR_RATIO: (f"standard error of a ratio of independent DEM runs, propagated by the jackknife over the {N_BLOCKS} "
                "time blocks of each run"),
    ERR_SEEDS: "jackknife standard error over independent seeds (leave one seed out)",
    ERR_NONE_MODELS: "no statistical error: both sides are model values at given inputs",
    ERR_NONE_QUOTED: "no statistical error: the DEM value is the paper-quoted one, and the model is fed quoted inputs",
    ERR_COUNT: "a count of comparisons, each decided at two standard errors of its own difference",
}

#: the tests a criterion applies to its value x (and ``center`` c, default 0)
TESTS = {
    "<": "x − c < t", ">": "x − c > t", "|x|<": "|x − c| < t", "|x|>": "|x − c| > t",
}


# ------------------------------------------------------------------------------------------ samples
@dataclass(frozen=True)
class Sample:
    """Means of named columns over one independent piece of data, with their leave-one-out replicas.

    ``full[name]`` is the mean of the column over all the data; ``reps[r][name]`` the mean without its
    ``r``-th part (time block or seed). Values may be scalars or arrays (a curve); NaNs are ignored.
    """

    full: Mapping[str, Any]
    reps: tuple[Mapping[str, Any], ...]
    is_exact: bool = False  # values without error (:meth:`exact`)

    @property
    def n(self) -> int:
        """Number of parts (blocks or seeds); fewer than 2 means no error can be estimated."""
        return len(self.reps)

    @classmethod
    def from_series(cls, columns: Mapping[str, Any], n_blocks: int = N_BLOCKS) -> "Sample":
        """Split equal-length time series into ``n_blocks`` consecutive blocks (correlated samples).

        Non-finite samples of a column are left out of that column's means; samples where every
        column is non-finite are dropped before the split, so that no block is empty of data (an
        empty block would count as a part of the jackknife and inflate its error). With fewer than
        ``n_blocks`` samples, one block per sample.
        """
        cols = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
        lengths = {len(v) for v in cols.values()}
        if len(lengths) > 1:
            raise ValueError(f"columns have different lengths {sorted(lengths)}")
        if cols:
            keep = np.any([np.isfinite(v) for v in cols.values()], axis=0)
            cols = {k: v[keep] for k, v in cols.items()}
        n = int(keep.sum()) if cols else 0
        nb = max(1, min(int(n_blocks), n))
        edges = np.linspace(0, n, nb + 1).round().astype(int)
        sums, counts = {}, {}
        for k, v in cols.items():
            ok = np.isfinite(v)
            vv = np.where(ok, v, 0.0)
            sums[k] = np.array([vv[a:b].sum() for a, b in zip(edges[:-1], edges[1:])])
            counts[k] = np.array([ok[a:b].sum() for a, b in zip(edges[:-1], edges[1:])], dtype=float)

        def mean(k, drop=None):
            s, c = sums[k].sum(), counts[k].sum()
            if drop is not None:
                s, c = s - sums[k][drop], c - counts[k][drop]
            return float(s / c) if c > 0 else math.nan

        full = {k: mean(k) for k in cols}
        reps = tuple({k: mean(k, b) for k in cols} for b in range(nb)) if nb >= 2 and n >= 2 else ()
        return cls(full, reps)

    @classmethod
    def from_seeds(cls, runs: Sequence[Mapping[str, Any]]) -> "Sample":
        """Independent seeds: ``runs[j][name]`` is seed j's value (scalar or curve of equal length).

        A seed without one finite value is left out (it is no part of the jackknife: counting it
        would inflate the error); NaNs within a seed are ignored by the means.
        """
        if not runs:
            raise ValueError("no seeds")
        keys = list(runs[0])
        arr = {k: np.array([np.asarray(r[k], dtype=float) for r in runs]) for k in keys}
        has_data = np.any([np.isfinite(v).reshape(len(runs), -1).any(axis=1) for v in arr.values()], axis=0)
        if has_data.any():
            arr = {k: v[has_data] for k, v in arr.items()}
        runs = [r for r, ok in zip(runs, has_data) if ok] or runs
        full = {k: np.nanmean(v, axis=0) for k, v in arr.items()}
        reps = ()
        if len(runs) >= 2:
            reps = tuple({k: np.nanmean(np.delete(v, j, axis=0), axis=0) for k, v in arr.items()} for j in range(len(runs)))
        return cls(full, reps)

    @classmethod
    def exact(cls, values: Mapping[str, Any]) -> "Sample":
        """Values without error (model inputs, quoted numbers)."""
        return cls(dict(values), (), True)


def derive(fn: Callable[..., Any], *samples: Sample) -> tuple[float, float]:
    """``fn(*means)`` at the samples' full means and its jackknife standard error (see the module).

    ``fn`` receives one mapping of means per sample, in order, and returns a number. The error is NaN
    when a data sample has fewer than 2 parts, or when a replica gives a non-finite value.
    """
    full = [s.full for s in samples]
    value = float(fn(*full))
    var = 0.0
    for i, s in enumerate(samples):
        if s.is_exact:
            continue
        if s.n < 2:
            return value, math.nan
        args = list(full)
        reps = []
        for r in s.reps:
            args[i] = r
            reps.append(float(fn(*args)))
        reps = np.array(reps)
        if not np.all(np.isfinite(reps)):
            return value, math.nan
        var += (s.n - 1) / s.n * float(np.sum((reps - reps.mean()) ** 2))
    return value, math.sqrt(var)


def mean_se(sample: Sample, name: str) -> tuple[float, float]:
    """Mean of one column and its standard error."""
    return derive(lambda m: m[name], sample)


def ratio_err(a: float, sa: float, b: float, sb: float) -> tuple[float, float]:
    """a/b and its first-order error for independent a, b: |a/b| √((σa/a)² + (σb/b)²)."""
    r = a / b
    return r, abs(r) * math.hypot(sa / a, sb / b)


def rms(x) -> float:
    """Root mean square of the finite entries."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if len(x) else math.nan


# ------------------------------------------------------------------------------------------ verdicts
def judge(value: float | None, error: float | None, test: str, threshold: float, *, center: float = 0.0,
          needs_error: bool = True) -> str:
    """The verdict of ``test`` on ``value`` (see :data:`TESTS`) against ``threshold``.

    :data:`UNDECIDED` when |(value − center) − threshold| ≤ 2 error (for the ``|x|`` tests, on
    |value − center|), or when an error was expected (``needs_error``) and is missing; :data:`UNTESTED`
    when there is no value.

    >>> judge(3.9, 1.8, "|x|<", 5.0), judge(6.3, 1.2, "|x|<", 5.0), judge(1.0, 1.0, "|x|<", 5.0)
    ('undecided', 'undecided', 'holds')
    >>> judge(9.0, 1.0, "|x|<", 5.0), judge(-9.0, None, "<", 5.0, needs_error=False)
    ('does not hold', 'holds')
    """
    if test not in TESTS:
        raise ValueError(f"test {test!r} is unknown: choose one of {', '.join(TESTS)}")
    if value is None or not math.isfinite(value):
        return UNTESTED
    q = value - center
    if test.startswith("|x|"):
        q = abs(q)
    if error is None or not math.isfinite(error):
        if needs_error:
            return UNDECIDED
        error = 0.0
    if abs(q - threshold) <= UNDECIDED_SE * error:
        return UNDECIDED
    ok = q < threshold if test.endswith("<") else q > threshold
    return HOLDS if ok else FAILS


def margin(value, error, test: str, threshold: float, center: float = 0.0) -> float | None:
    """Distance of the (possibly absolute) value from the threshold in standard errors, or None."""
    if value is None or error is None or not (math.isfinite(value) and math.isfinite(error)) or error == 0:
        return None
    q = value - center
    if test.startswith("|x|"):
        q = abs(q)
    return float((q - threshold) / error)
