"""The HTML report in a real headless browser (Chromium over its DevTools protocol): it loads with no
console error, no uncaught exception, no failed load, and every figure decodes (naturalWidth > 0)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from _browser import find_chromium, load_page
from sskt.reproduce import run_all

CHROMIUM = find_chromium()
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install chromium; "
                                                          ".ci/run installs it)")


def _engine(case, out=None, progress=False):
    """A quick stand-in for the DEM: smooth, hand-made series of every column (figures need no physics)."""
    from types import SimpleNamespace

    t = np.linspace(0, case.duration, 48)
    n = case.system.n_particles
    rng = np.random.default_rng(int(case.system.n_particles + 1000 * case.system.phi))
    Tk = case.initial.T_k * np.exp(-t / (3 * case.duration)) * (1 + 0.01 * rng.standard_normal(len(t)))
    one = np.ones_like(t)
    ser = {"t": t, "T_k": Tk, "T_e": 0.1 * Tk, "T_g": Tk * (1 + 0.1 / 3), "E_kin": Tk, "E_el": Tk,
           "n_contacts": 0.1 * n * one, "contacts_per_particle": 0.2 * one, "collision_rate": 100.0 * one,
           "binary_fraction": 0.5 * one, "mean_contact_duration": case.material_obj().contact_time * 1.1 * one,
           "p_kin": Tk, "p_col": 2 * Tk, "p": 3 * Tk, "tau_xy": Tk}
    return SimpleNamespace(series=ser)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser-report")
    run_all(out, "tiny", only=["fig1", "fig2a", "fig2b", "fig3", "fig4", "fig5", "table2", "fig8", "fig9"],
            engine=_engine, log=lambda m: None)
    return out


def _problems(page: dict) -> list:
    bad = [f"console.{t}: {x}" for t, x in page["console"] if t in ("error", "assert", "warning")]
    bad += [f"exception: {x}" for x in page["exceptions"]]
    bad += [f"log {lvl} ({src}): {txt} {url}" for lvl, src, txt, url in page["log"] if lvl in ("error", "warning")]
    bad += [f"image not loaded: {src}" for src, ok, w in page["images"] if not (ok and w > 0)]
    return bad


def test_report_loads_clean_and_every_figure_shows(report):
    page = load_page(report / "report.html", CHROMIUM)
    assert len(page["images"]) >= 9  # one figure per recipe at least
    assert _problems(page) == []
    assert page["console"] == []  # the report runs no script at all


def test_the_browser_check_catches_a_missing_figure_and_a_script_error(report, tmp_path):
    """The same check on a copy with one figure removed and one failing script must complain."""
    copy = tmp_path / "copy"
    shutil.copytree(report, copy, ignore=shutil.ignore_patterns("_dem"))
    (copy / "fig1" / "fig1.png").unlink()
    html = (copy / "report.html").read_text()
    (copy / "report.html").write_text(html.replace("</body>", "<script>console.error('broken'); undefinedCall();</script></body>"))
    bad = _problems(load_page(copy / "report.html", CHROMIUM))
    assert any("image not loaded: fig1/fig1.png" in b for b in bad)
    assert any(b.startswith("console.error: broken") for b in bad)
    assert any("undefinedCall" in b for b in bad)
