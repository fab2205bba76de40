"""The documentation: the site builds with warnings as errors, and every `conventions §N` cited exists.

The site (``docs/``, Sphinx + MyST + autodoc) is built into a temporary folder with ``-W``, so a broken
cross-reference, a docstring that does not parse, or a link to a missing page or anchor fails here.
"""

from __future__ import annotations

import re
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
CONVENTIONS = DOCS / "conventions.md"

# where the project's own words live (the generated outputs under results/ are not cited from)
CITING = [ROOT / "src", ROOT / "tests", ROOT / "benchmarks", ROOT / "examples", DOCS,
          ROOT / "README.md", ROOT / "ARCHITECTURE.md"]
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".rst"}

_HEADING = re.compile(r"^## §(\d+) ", re.M)
# "conventions §3", "conventions §§3–4", "conventions §§2, 11", "conventions §4, §5"
_CITE = re.compile(r"conventions\s+(§§?\s*\d+(?:\s*(?:[–-]|,\s*§?|and\s+§?)\s*\d+)*)")


def _sections() -> dict[int, int]:
    """Section number -> line number of its heading on the conventions page."""
    text = CONVENTIONS.read_text(encoding="utf-8")
    return {int(m.group(1)): text.count("\n", 0, m.start()) + 1 for m in _HEADING.finditer(text)}


def _cited(spec: str) -> list[int]:
    nums = [int(n) for n in re.findall(r"\d+", spec)]
    if re.search(r"\d\s*[–-]\s*\d", spec) and len(nums) == 2:
        return list(range(nums[0], nums[1] + 1))
    return nums


def _files():
    for base in CITING:
        paths = [base] if base.is_file() else sorted(p for p in base.rglob("*") if p.is_file())
        for p in paths:
            if p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts and "_build" not in p.parts:
                yield p


def test_conventions_page_has_sections_1_to_11_with_stable_anchors():
    text = CONVENTIONS.read_text(encoding="utf-8")
    sections = _sections()
    assert sorted(sections) == list(range(1, 12)), sorted(sections)
    for n in sections:
        # a MyST target (sN)= right above the heading: the anchor conventions.html#sN
        assert re.search(rf"^\(s{n}\)=\n## §{n} ", text, re.M), f"§{n} has no (s{n})= anchor above its heading"


def test_every_cited_conventions_section_exists():
    sections = _sections()
    bad, n_cited = [], 0
    for path in _files():
        for lineno, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            for m in _CITE.finditer(line):
                for n in _cited(m.group(1)):
                    n_cited += 1
                    if n not in sections:
                        bad.append(f"{path.relative_to(ROOT)}:{lineno}: cites conventions §{n}")
    assert not bad, "sections that docs/conventions.md does not have:\n" + "\n".join(bad)
    assert n_cited > 50  # the code does cite the page (guards the pattern itself)


def test_nothing_cites_a_document_users_do_not_have():
    gone = "physics" + "-notes"  # spelt so that this file does not match itself
    hits = [f"{p.relative_to(ROOT)}:{i}" for p in _files()
            for i, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
            if gone in line]
    assert not hits, f"cite docs/conventions.md (conventions §N) instead of {gone}:\n" + "\n".join(hits)


def test_case_table_is_generated_from_the_schema():
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        import sskt_docs
    finally:
        sys.path.pop(0)
    from sskt.dem import Case

    rows = {(r[0], r[1]): r for r in sskt_docs.case_rows()}
    for section, field in Case.model_fields.items():
        for key in field.annotation.model_fields:
            assert (section, key) in rows, f"[{section}] {key} missing from the generated table"
    assert rows[("material", "d")][3] == "m" and rows[("material", "d")][4] == "required"
    assert rows[("material", "e")][5] == "> 0, ≤ 1"
    assert rows[("neighbor", "skin")][4] == "``0.1``"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site built once for this file's tests: (the sphinx-build process, its html folder)."""
    out = tmp_path_factory.mktemp("site")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
           "-d", str(out / "doctrees"), str(DOCS), str(out / "html")]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    return proc, out / "html"


def _built(site) -> Path:
    proc, html = site
    assert proc.returncode == 0, f"sphinx-build failed:\n{proc.stdout}\n{proc.stderr}"
    return html


def test_site_builds_with_warnings_as_errors(site):
    html = _built(site)
    assert (html / "conventions.html").is_file() and (html / "api" / "theory.html").is_file()
    cases = (html / "guide" / "cases.html").read_text(encoding="utf-8")
    assert "dt_per_contact" in cases and "kg/m^3" in cases  # the generated table is on the page
    cli = (html / "cli.html").read_text(encoding="utf-8")
    from sskt.cli import _COMMANDS

    commands = ["predict"] + [c.replace("_cmd", "").replace("_", "-") for _, names in _COMMANDS for c in names]
    commands += ["dem " + c for c in ("run", "compile", "deck", "collect", "sweep")]
    missing = [c for c in commands if f'id="sskt-{c.replace(" ", "-")}"' not in cli]
    assert not missing, f"the command-line page lacks the commands {missing}"
    assert "instead of --material" in cli and "\u2013material" not in cli  # an option name stays as typed


# What a reader must not see as text on a page: a role that did not parse (":ref:`x`", ":data:"), a
# backtick, TeX that was not marked as math ("$x$", "\\frac", "T_k^{1/2}", "g_{0,f}"), and autodoc's
# "alias of" for a type alias documented as a constant.
_RAW_MARKUP = re.compile(
    r":(?:func|class|meth|mod|attr|data|exc|obj|ref|doc|math|term|numref|eq|any|py:\w+):"
    r"|`|\$|\\[A-Za-z]+|\^\{|_\{|\balias of\b")
_GENERATED = {"genindex.html", "search.html", "py-modindex.html"}


def _page_text(path: Path) -> str:
    """The words of a built page as a reader sees them: its article without math, code and signatures."""
    from bs4 import BeautifulSoup  # a dependency of the furo theme

    soup = BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")
    article = soup.find("article") or soup.body
    for tag in article.select("script, style, .math, pre, code, .highlight, .sig, .headerlink"):
        tag.decompose()
    return " ".join(article.get_text(" ").split())


def raw_markup(html: Path) -> list[str]:
    """``page: …context…`` for every piece of unrendered markup in the built site ``html``."""
    bad = []
    for path in sorted(html.rglob("*.html")):
        if path.name in _GENERATED or "_sources" in path.parts:
            continue
        text = _page_text(path)
        bad += [f"{path.relative_to(html)}: ...{text[max(0, m.start() - 60):m.end() + 40]}..."
                for m in _RAW_MARKUP.finditer(text)]
    return bad


def test_pages_show_no_unrendered_markup(site):
    """Every role, every literal and every formula of the guides, the conventions page and the
    docstrings is rendered: none is left on a page as its source text."""
    bad = raw_markup(_built(site))
    assert not bad, "markup shown as text (write math as $..$ in pages, :math:`..` in docstrings):\n" + "\n".join(bad)


def documented_objects(html: Path) -> set[str]:
    """The Python objects the built site documents (its objects.inv)."""
    raw = (html / "objects.inv").read_bytes()
    body = zlib.decompress(raw.split(b"\n", 4)[4]).decode("utf-8")
    return {m.group(1) for m in re.finditer(r"^(\S+) py:\w+ ", body, re.M)}


PUBLIC_MODULES = ("sskt", "sskt.dem", "sskt.analyze", "sskt.reproduce", "sskt.flows")


def undocumented_public_names(html: Path) -> list[str]:
    """The names of the public modules' ``__all__`` that no entry of the site documents (an entry
    counts where it documents the same object, under the module that defines it)."""
    import importlib

    documented = documented_objects(html)
    by_name: dict[str, list[str]] = {}
    for full in documented:
        by_name.setdefault(full.rpartition(".")[2], []).append(full)

    def lookup(full):
        mod, _, attr = full.rpartition(".")
        for i in range(mod.count(".") + 1, 0, -1):
            head = ".".join(mod.split(".")[:i])
            try:
                obj = importlib.import_module(head)
            except ImportError:
                continue
            try:
                for part in mod.split(".")[i:] + [attr]:
                    obj = getattr(obj, part)
            except AttributeError:
                return None
            return obj
        return None

    missing = []
    for modname in PUBLIC_MODULES:
        module = importlib.import_module(modname)
        for name in module.__all__:
            obj = getattr(module, name)
            if f"{modname}.{name}" in documented:
                continue
            if not any(lookup(full) is obj for full in by_name.get(name, [])):
                missing.append(f"{modname}.{name}")
    return missing


def test_every_public_name_is_documented(site):
    """Each name in ``__all__`` of sskt, sskt.dem, sskt.analyze, sskt.reproduce and sskt.flows has an
    entry on the API pages (a name without a docstring or doc comment has none)."""
    missing = undocumented_public_names(_built(site))
    assert not missing, f"public names without an entry on the API pages: {missing}"


def test_dem_guide_lists_every_series_column():
    """The DEM guide's `series.csv` item names every column a built-in run writes (the pressure-tensor
    components as "the pressure tensor")."""
    from sskt.dem.run.columns import SERIES_COLUMNS, SHEAR_COLUMNS

    text = (DOCS / "guide" / "dem.md").read_text(encoding="utf-8")
    item = text[text.index("- `series.csv`"):text.index("- `summary.json`")]
    words = set(re.findall(r"\w+", item))
    missing = [c for c in SERIES_COLUMNS + SHEAR_COLUMNS if c not in words]
    assert not missing, f"docs/guide/dem.md does not list the series columns {missing}"
    assert "pressure tensor" in item


def test_the_skin_notes_of_a_run_point_to_a_section_the_docs_have():
    from sskt.dem.run.common import skin_hint

    dem = (DOCS / "guide" / "dem.md").read_text(encoding="utf-8")
    for hint in (skin_hint(1000, 200, 0.1), skin_hint(10000, 10, 0.5)):
        m = re.search(r"see '([^']+)' in the DEM guide, docs/guide/dem\.md", hint)
        assert m and f"\n## {m.group(1)}\n" in dem, hint


def test_every_command_has_its_whole_first_sentence_as_its_short_help():
    """`sskt --help` lists each command by the first sentence of its help; an abbreviation's full stop
    ("Fig. 7") must not end that sentence early (it left "(paper Fig." with an open parenthesis)."""
    import click

    from sskt.cli import _register, cli

    _register()
    bad = []

    def walk(group, prefix):
        for name, cmd in group.commands.items():
            short = cmd.get_short_help_str(limit=10**6)
            if short.count("(") != short.count(")") or re.search(r"\b(Figs?|Eqs?|Sec)\.$", short):
                bad.append(f"sskt {prefix}{name}: {short!r}")
            if isinstance(cmd, click.Group):
                walk(cmd, f"{prefix}{name} ")

    walk(cli, "")
    assert not bad, "short helps cut at an abbreviation:\n" + "\n".join(bad)


def _shown_commands(text: str):
    """Every `sskt ...` command a page shows: the lines of its ```sh blocks (comments cut, `&&` and `;`
    split) and its inline code spans that start with `sskt `."""
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.splitlines():
            for part in re.split(r"&&|;", line.split("#")[0]):
                part = re.sub(r"^\.venv/bin/", "", part.strip())
                if part.startswith("sskt "):
                    yield part
    for span in re.findall(r"`(sskt [^`]+)`", text):
        yield " ".join(span.split())


def test_every_command_the_docs_show_uses_options_the_command_has():
    """Each `sskt` command in the README, the guides and the examples' comments names a command that
    exists and only options that command takes (a renamed option fails here, not in a user's shell)."""
    import shlex

    import click

    from sskt.cli import _register, cli

    _register()
    pages = [ROOT / "README.md", ROOT / "ARCHITECTURE.md", *sorted(DOCS.rglob("*.md"))]
    texts = {p: p.read_text(encoding="utf-8") for p in pages if "_build" not in p.parts}
    for p in sorted((ROOT / "examples").rglob("*.toml")):  # "# sskt cooling --config ..." first lines
        texts[p] = "```sh\n" + "\n".join(re.findall(r"^#\s*(sskt .*)$", p.read_text(encoding="utf-8"), re.M)) + "\n```"
    bad, n = [], 0
    for path, text in texts.items():
        for shown in _shown_commands(text):
            words = shlex.split(re.sub(r"\[([^\]]*)\]", r"\1", shown))[1:]  # "[--np N]": an optional part
            cmd = cli
            while isinstance(cmd, click.Group) and words and words[0] in cmd.commands:
                cmd = cmd.commands[words.pop(0)]
            if isinstance(cmd, click.Group) and words and not words[0].startswith("-"):
                if "/" not in words[0]:  # "sskt cooling/shear/regime-map" names several
                    bad.append(f"{path.relative_to(ROOT)}: {shown!r}: no command {words[0]!r}")
                continue
            n += 1
            opts = {o for prm in cmd.params for o in (*prm.opts, *prm.secondary_opts)} | {"-h", "--help"}
            bad += [f"{path.relative_to(ROOT)}: {shown!r}: {w.split('=')[0]} is not an option of it"
                    for w in words if w.startswith("--") and w.split("=")[0] not in opts]
    assert not bad, "\n".join(bad)
    assert n > 40  # the pages do show commands (guards the patterns)


def test_relative_links_outside_the_site_point_to_files_and_anchors_that_exist():
    """The README and ARCHITECTURE.md are read on their own (the site's -W build does not see them):
    each relative link names a file of the repository and, for the conventions page, a §N anchor it has."""
    bad = []
    for page in (ROOT / "README.md", ROOT / "ARCHITECTURE.md"):
        for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path) if path else page
            if not dest.exists():
                bad.append(f"{page.name}: {target} (no such file)")
            elif anchor and not re.search(rf"^\({re.escape(anchor)}\)=$", dest.read_text(encoding="utf-8"), re.M):
                bad.append(f"{page.name}: {target} (no target ({anchor})= there)")
    assert not bad, "\n".join(bad)
