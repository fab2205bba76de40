"""Every output file of sskt is replaced atomically: a write that fails or is interrupted halfway (a
full disk, Ctrl-C, SIGTERM, an error of the serializer) leaves the previous file as it was and no
temporary file beside it; a write that succeeds was fsynced before it took the target's place.

The writers are torn on purpose: Matplotlib's ``savefig``, the ``csv`` writer, ``numpy.savetxt`` and
``numpy.savez`` are replaced by versions that write part of their output and then raise.
"""

from __future__ import annotations

import csv
import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.figure  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from sskt import _atomic  # noqa: E402
from sskt.cli import main  # noqa: E402

MAT = ["--d", "1e-3", "--rho", "2500", "--k", "1e3", "--e", "0.9"]
#: the ``--out`` commands of the flows and of the closures, each at a small grid
COMMANDS = {
    "predict": ["predict", *MAT, "--phi", "0.3", "--T-k", "0.01"],
    "cooling": ["cooling", *MAT, "--T-k0", "0.01", "--n-points", "5"],
    "shear": ["shear", "--n-phi", "3"],
    "regime-map": ["regime-map", "--n-k-star", "3", "--n-phi", "3", "--mu", "0.5"],
}
#: a small case (of the deck, the reproduction cache)
DECK_CASE = {"material": {"d": 1e-3, "rho": 2500.0, "k": 1e3, "e": 0.9}, "system": {"n_particles": 100, "phi": 0.2, "seed": 1},
             "initial": {"T_k": 0.05}, "run": {"duration": 1e-3}}
SRC = str(Path(_atomic.__file__).resolve().parents[1])


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(Path(folder).iterdir())}


def temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in Path(folder).rglob("*") if ".tmp" in p.name)


# ------------------------------------------------------------------------- torn serializers
def enospc():
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.fixture
def torn_savefig(monkeypatch):
    """``savefig`` writes the start of a PNG, then Ctrl-C arrives."""

    def savefig(self, fname, *args, **kwargs):
        data = b"\x89PNG\r\n\x1a\n torn"
        if hasattr(fname, "write"):
            fname.write(data)
        else:
            Path(fname).write_bytes(data)
        raise KeyboardInterrupt

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)


@pytest.fixture
def torn_csv(monkeypatch):
    """A ``csv`` writer whose first row is written, after which the disk is full."""
    real = csv.writer

    class Torn:
        def __init__(self, fh, *args, **kwargs):
            self.w = real(fh, *args, **kwargs)

        def writerow(self, row):
            self.w.writerow(row)
            raise enospc()

        def writerows(self, rows):
            for row in rows:
                self.writerow(row)

    monkeypatch.setattr(csv, "writer", Torn)


def torn_numpy(monkeypatch, name):
    """``numpy.<name>`` writes a few bytes, then the disk is full."""

    def torn(fname, *args, **kwargs):
        if hasattr(fname, "write"):
            fname.write(b"torn" if "b" in getattr(fname, "mode", "b") else "torn")
        else:
            Path(fname if str(fname).endswith((".npz", ".csv", ".txt", ".lammps")) or name == "savetxt"
                 else str(fname) + ".npz").write_bytes(b"torn")
        raise enospc()

    monkeypatch.setattr(np, name, torn)


@pytest.fixture
def durability(monkeypatch):
    """Records each fsync (of a file: its path; of a folder: the folder) and each rename."""
    events: list[tuple[str, str]] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        return real_fsync(fd)

    def replace(src, dst, *args, **kwargs):
        events.append(("replace", f"{os.fspath(src)} -> {os.fspath(dst)}"))
        return real_replace(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    return events


def assert_durable(events, targets):
    """Each target was renamed into place after its temporary file was fsynced, and its folder was
    fsynced after the rename."""
    for target in map(str, targets):
        renames = [i for i, (kind, what) in enumerate(events) if kind == "replace" and what.endswith(" -> " + target)]
        assert renames, f"{target} was not renamed into place: {events}"
        i = renames[-1]
        src = events[i][1].split(" -> ")[0]
        assert ("fsync", src) in events[:i], f"{src} renamed over {target} without fsync"
        assert ("fsync", str(Path(target).parent)) in events[i + 1:], f"folder of {target} not fsynced"


# ------------------------------------------------------------------------- the shared writer
def test_a_failed_write_leaves_the_previous_file_and_no_temporary(tmp_path):
    target = tmp_path / "a.csv"
    target.write_text("old\n")

    def half_then_fail(fh):
        fh.write(b"new, half of it")
        raise ValueError("serializer failed")

    with pytest.raises(ValueError, match="serializer failed"):
        _atomic.write_atomic(target, writer=half_then_fail)
    with pytest.raises(KeyboardInterrupt):
        with _atomic.atomic_open(target, "w") as fh:
            fh.write("new, half")
            raise KeyboardInterrupt
    assert target.read_text() == "old\n" and temporaries(tmp_path) == []


def test_a_failed_rename_is_one_error_naming_the_target(tmp_path, monkeypatch):
    target = tmp_path / "a.json"
    target.write_text("{}\n")

    def refused(src, dst):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(os, "replace", refused)
    with pytest.raises(_atomic.OutputError, match=f"cannot write {target}: Permission denied"):
        _atomic.write_atomic(target, '{"a": 1}\n')
    assert target.read_text() == "{}\n" and temporaries(tmp_path) == []


def test_temporary_names_differ_between_writes_and_processes(tmp_path):
    a, b = _atomic.temporary_path(tmp_path / "x.csv"), _atomic.temporary_path(tmp_path / "x.csv")
    assert a != b and a.parent == tmp_path and f".{os.getpid()}-" in a.name and a.name.endswith(".tmp")
    child = subprocess.run([sys.executable, "-c", "from sskt._atomic import temporary_path; print(temporary_path('x.csv'))"],
                           env={**os.environ, "PYTHONPATH": SRC}, capture_output=True, text=True, check=True)
    assert f".{os.getpid()}-" not in child.stdout


def test_the_file_keeps_its_permissions_and_text_is_utf8(tmp_path):
    _atomic.write_atomic(tmp_path / "a.txt", "φ = 0.3\n")
    (tmp_path / "b.txt").write_text("φ = 0.3\n", encoding="utf-8")
    assert (tmp_path / "a.txt").read_bytes() == (tmp_path / "b.txt").read_bytes()
    assert (tmp_path / "a.txt").stat().st_mode == (tmp_path / "b.txt").stat().st_mode


def test_sigterm_mid_write_leaves_the_previous_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    script = textwrap.dedent(f"""
        import sys, time
        from sskt._signals import raise_on_sigterm
        from sskt._atomic import write_atomic
        raise_on_sigterm()
        def slow(fh):
            fh.write(b"new, half")
            print("writing", flush=True)
            time.sleep(60)
        try:
            write_atomic({str(target)!r}, writer=slow)
        except KeyboardInterrupt:
            sys.exit(143)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], env={**os.environ, "PYTHONPATH": SRC},
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    assert len(temporaries(tmp_path)) == 1  # the write is under way beside the target
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 143
    assert target.read_text() == "old\n" and temporaries(tmp_path) == []


def test_stale_temporaries_of_dead_writers_are_removed_with_the_folder_lock(tmp_path):
    from sskt.dem.run.files import FolderLock

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f"summary.json.{dead.pid}-0.tmp"
    live = tmp_path / f"summary.json.{os.getppid()}-0.tmp"  # a live process (pytest's parent) writing
    other = tmp_path / "user.tmp"  # not a temporary of sskt
    for p in (stale, live, other):
        p.write_text("x")
    FolderLock(tmp_path).release()
    assert not stale.exists() and live.exists() and other.exists()


@pytest.mark.parametrize("suffix,magic", [("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")])
def test_a_figure_keeps_the_format_of_its_suffix_and_its_bytes(tmp_path, suffix, magic):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    _atomic.save_figure_atomic(fig, tmp_path / f"f.{suffix}", dpi=50)
    assert (tmp_path / f"f.{suffix}").read_bytes().startswith(magic)
    if suffix == "png":  # the PNG of savefig(path), byte for byte (other formats hold a date)
        fig.savefig(tmp_path / "direct.png", dpi=50)
        assert (tmp_path / "f.png").read_bytes() == (tmp_path / "direct.png").read_bytes()
    _atomic.save_figure_atomic(fig, tmp_path / "noext", format="png", dpi=50)
    assert (tmp_path / "noext").read_bytes().startswith(b"\x89PNG")
    plt.close(fig)
    assert temporaries(tmp_path) == []


# ------------------------------------------------------------------------- predict, cooling, shear, regime-map --out
@pytest.fixture(scope="module")
def first_outputs(tmp_path_factory):
    """Each command's files of one normal run, and the folder they are in."""
    out = {}
    for name, argv in COMMANDS.items():
        folder = tmp_path_factory.mktemp(name)
        assert main([*argv, "--out", str(folder)]) == 0
        out[name] = (folder, snapshot(folder))
    return out


def rerun_over(first_outputs, name, tmp_path):
    """The folder of a normal run, copied: the second run writes over it."""
    folder, files = first_outputs[name]
    again = tmp_path / "o"
    again.mkdir()
    for n, data in files.items():
        (again / n).write_bytes(data)
    return again, files


@pytest.mark.parametrize("name", list(COMMANDS))
def test_ctrl_c_in_savefig_leaves_the_previous_files(first_outputs, name, tmp_path, torn_savefig, capsys):
    out, before = rerun_over(first_outputs, name, tmp_path)
    assert main([*COMMANDS[name], "--out", str(out)]) == 130
    assert snapshot(out) == before and temporaries(out) == []


@pytest.mark.parametrize("name", list(COMMANDS))
def test_a_full_disk_in_the_csv_leaves_the_previous_files(first_outputs, name, tmp_path, torn_csv, capsys):
    out, before = rerun_over(first_outputs, name, tmp_path)
    assert main([*COMMANDS[name], "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "No space left on device" in err[0] and str(out) in err[0], err
    assert snapshot(out) == before and temporaries(out) == []


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_file_is_fsynced_before_it_replaces_the_old_one(first_outputs, name, tmp_path, durability):
    out, before = rerun_over(first_outputs, name, tmp_path)
    assert main([*COMMANDS[name], "--out", str(out)]) == 0
    assert snapshot(out) == before  # the same bytes as the first run
    assert_durable(durability, [out / n for n in before])


# ------------------------------------------------------------------------- reproduce: figures, CSV, JSON, report, cache
def test_reproduce_writers_leave_the_previous_file_when_torn(tmp_path, torn_savefig, torn_csv):
    from sskt.reproduce.core import figure, save_figure, write_csv

    (tmp_path / "fig1.csv").write_text("old\n")
    (tmp_path / "fig1.png").write_bytes(b"old png")
    with pytest.raises(_atomic.OutputError, match="fig1.csv: No space left"):
        write_csv(tmp_path / "fig1.csv", {"x": [1.0, 2.0]}, {"phi": 0.3})
    fig, _ = figure()
    with pytest.raises(KeyboardInterrupt):
        save_figure(fig, tmp_path / "fig1.png")
    assert not plt.get_fignums()  # the figure is closed all the same
    assert (tmp_path / "fig1.csv").read_text() == "old\n" and (tmp_path / "fig1.png").read_bytes() == b"old png"
    assert temporaries(tmp_path) == []


def test_reproduce_cache_entry_torn_in_savez_leaves_no_temporary(tmp_path, monkeypatch):
    from sskt.reproduce.core import run_into_cache

    from _fake_dem import fake_engine

    torn_numpy(monkeypatch, "savez_compressed")
    with pytest.raises(_atomic.OutputError, match="series.npz: No space left"):
        run_into_cache(DECK_CASE, "t", tmp_path / "c", engine=fake_engine)
    assert not (tmp_path / "c" / "series.npz").exists() and temporaries(tmp_path) == []


def test_reproduce_files_are_fsynced(tmp_path, durability):
    from sskt.reproduce.core import figure, run_into_cache, save_figure, write_csv, write_json
    from sskt.reproduce.report import write_report

    from _fake_dem import fake_engine

    run_into_cache(DECK_CASE, "t", tmp_path / "c", engine=fake_engine)
    write_csv(tmp_path / "fig1.csv", {"x": [1.0]})
    write_json(tmp_path / "result.json", {"a": 1})
    save_figure(figure()[0], tmp_path / "fig1.png")
    write_report(tmp_path, {})
    c = tmp_path / "c"
    assert_durable(durability, [c / "series.npz", c / "case.toml", c / "meta.json", tmp_path / "fig1.csv",
                                tmp_path / "result.json", tmp_path / "fig1.png", tmp_path / "report.html",
                                tmp_path / "report.md", tmp_path / "report.json"])


# ------------------------------------------------------------------------- dem sweep summary.csv
def test_sweep_summary_torn_leaves_the_previous_table_and_no_temporary(tmp_path, torn_csv):
    from sskt.dem.run.sweep import _write_table

    (tmp_path / "summary.csv").write_text("case_id,status\nc0,done\n")
    with pytest.raises(_atomic.OutputError, match="summary.csv: No space left"):
        _write_table(tmp_path / "summary.csv", [], {})
    assert (tmp_path / "summary.csv").read_text() == "case_id,status\nc0,done\n" and temporaries(tmp_path) == []


def test_sweep_summary_is_fsynced(tmp_path, durability):
    from sskt.dem.run.sweep import _write_table

    _write_table(tmp_path / "summary.csv", [], {})
    assert (tmp_path / "summary.csv").read_bytes() == b"case_id,status\r\n"  # as csv.DictWriter writes it
    assert_durable(durability, [tmp_path / "summary.csv", tmp_path / "summary.json"])


# ------------------------------------------------------------------------- analyze --out: the comparison files
def test_analyze_comparison_torn_leaves_the_previous_files(tmp_path, torn_csv):
    from sskt.analyze.compare import write_comparison

    (tmp_path / "comparison.csv").write_text("old\n")
    with pytest.raises(_atomic.OutputError, match="comparison.csv: No space left"):
        write_comparison(tmp_path, [], {"phi": 0.3})
    assert (tmp_path / "comparison.csv").read_text() == "old\n" and temporaries(tmp_path) == []


def test_analyze_comparison_is_fsynced(tmp_path, durability):
    from sskt.analyze.compare import write_comparison

    assert write_comparison(tmp_path, [], {"phi": 0.3}) == ["comparison.csv", "comparison.md"]
    assert_durable(durability, [tmp_path / "comparison.csv", tmp_path / "comparison.md"])


# ------------------------------------------------------------------------- dem deck, collect's series, State.save
@pytest.fixture
def deck_case(tmp_path):
    import tomli_w

    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(DECK_CASE))
    return path


def test_dem_deck_torn_data_file_leaves_the_previous_deck(tmp_path, deck_case, monkeypatch, capsys):
    out = tmp_path / "deck"
    assert main(["dem", "deck", str(deck_case), "--out", str(out)]) == 0
    before = snapshot(out)
    torn_numpy(monkeypatch, "savetxt")
    assert main(["dem", "deck", str(deck_case), "--out", str(out)]) == 1
    assert "data.lammps: No space left" in capsys.readouterr().err
    assert snapshot(out) == before and temporaries(out) == []


def test_dem_deck_files_are_fsynced(tmp_path, deck_case, durability):
    out = tmp_path / "deck"
    assert main(["dem", "deck", str(deck_case), "--out", str(out)]) == 0
    assert_durable(durability, [out / n for n in ("data.lammps", "in.lammps", "case.resolved.toml", "run.slurm")])


def test_collected_series_torn_leaves_the_previous_file(tmp_path, monkeypatch, durability):
    from sskt.dem.lammps.run import write_series_csv

    series = {"t": np.array([0.0, 1e-3]), "T_k": np.array([0.05, 0.04])}
    write_series_csv(tmp_path / "series.csv", series)
    assert_durable(durability, [tmp_path / "series.csv"])
    before = (tmp_path / "series.csv").read_bytes()
    assert before.startswith(b"t,T_k\n")
    torn_numpy(monkeypatch, "savetxt")
    with pytest.raises(_atomic.OutputError, match="series.csv: No space left"):
        write_series_csv(tmp_path / "series.csv", {"t": np.zeros(3), "T_k": np.zeros(3)})
    assert (tmp_path / "series.csv").read_bytes() == before and temporaries(tmp_path) == []


def test_state_save_torn_leaves_the_previous_state_and_no_temporary(tmp_path, monkeypatch):
    from sskt.dem import State

    rng = np.random.default_rng(1)
    state = State(x=rng.uniform(0, 0.01, (8, 3)), v=rng.standard_normal((8, 3)), radius=np.full(8, 5e-4),
                  mass=np.full(8, 1e-6), box=np.full(3, 0.01))
    state.save(tmp_path / "s.npz")
    before = (tmp_path / "s.npz").read_bytes()
    assert State.load(tmp_path / "s.npz").x.tobytes() == state.x.tobytes()
    torn_numpy(monkeypatch, "savez")
    with pytest.raises(_atomic.OutputError, match="s.npz: No space left"):
        state.save(tmp_path / "s.npz")
    assert (tmp_path / "s.npz").read_bytes() == before and temporaries(tmp_path) == []
