"""Sphinx extension of the sskt docs: tables generated from the code at build time.

``case-schema`` — every key of a DEM case file, with its type, unit, default and allowed range, read
from the pydantic schema of :class:`sskt.dem.Case` (so the page cannot drift from what
:func:`sskt.dem.load_case` accepts).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

_UNIT = re.compile(r"\s*\[([^\]]*)\]")


def _ref(schema: dict, prop: dict) -> dict:
    """Follow a ``$ref`` (and the ``anyOf [X, null]`` of an optional key) to the property's schema."""
    if "$ref" in prop:
        return schema["$defs"][prop["$ref"].split("/")[-1]]
    return prop


def _variants(prop: dict) -> list[dict]:
    return [p for p in prop.get("anyOf", [prop]) if p.get("type") != "null"]


def _type(prop: dict) -> str:
    names = []
    for p in _variants(prop):
        if "enum" in p or "const" in p:
            names.append("string")
        else:
            names.append({"number": "float", "integer": "int", "boolean": "bool", "string": "string"}.get(p.get("type", ""), p.get("type", "?")))
    return " or ".join(dict.fromkeys(names))


def _range(prop: dict) -> str:
    parts = []
    for p in _variants(prop):
        if "enum" in p:
            parts.append(", ".join(f"``{v!r}``".replace("'", '"') for v in p["enum"]))
        if "const" in p:
            parts.append(f'``"{p["const"]}"``')
        lo = ("> ", p["exclusiveMinimum"]) if "exclusiveMinimum" in p else ("≥ ", p["minimum"]) if "minimum" in p else None
        hi = ("< ", p["exclusiveMaximum"]) if "exclusiveMaximum" in p else ("≤ ", p["maximum"]) if "maximum" in p else None
        bounds = []
        if lo:
            bounds.append(f"{lo[0]}{_num(lo[1])}")
        if hi:
            bounds.append(f"{hi[0]}{_num(hi[1])}")
        if bounds:
            parts.append(", ".join(bounds))
    if not parts and any(p.get("type") == "boolean" for p in _variants(prop)):
        return "``true``, ``false``"
    return "; ".join(parts) or "any"


def _num(v) -> str:
    return f"{v:g}" if isinstance(v, float) else f"{v:,}".replace(",", " ") if isinstance(v, int) and abs(v) >= 10**5 else str(v)


def _default(prop: dict, required: bool) -> str:
    if required:
        return "required"
    if "default" not in prop:
        return "—"
    d = prop["default"]
    if d is None:
        return "none"
    if isinstance(d, bool):
        return f"``{str(d).lower()}``"
    if isinstance(d, str):
        return f'``"{d}"``'
    if isinstance(d, float):
        return f"``{d:.6g}``"
    return f"``{d}``"


def case_rows() -> list[tuple[str, str, str, str, str, str, str]]:
    """(section, key, type, unit, default, allowed, meaning) for every key of a case file."""
    from sskt.dem import Case

    schema = Case.model_json_schema()
    rows = []
    for section, sprop in schema["properties"].items():
        sec = _ref(schema, sprop)
        required = set(sec.get("required", []))
        for key, prop in sec.get("properties", {}).items():
            desc = prop.get("description", "")
            m = _UNIT.search(desc)
            unit = m.group(1) if m else ""
            meaning = _UNIT.sub("", desc, count=1).strip() if m else desc
            rows.append((section, key, _type(prop), unit, _default(prop, key in required), _range(prop), meaning))
    return rows


def _cell(text: str) -> nodes.entry:
    """A table cell; ````x```` spans become inline literals."""
    para = nodes.paragraph()
    for i, part in enumerate(re.split(r"``(.+?)``", text)):
        if part:
            para += nodes.literal(part, part) if i % 2 else nodes.Text(part)
    return nodes.entry("", para)


class CaseSchema(SphinxDirective):
    """The table of every case-file key, generated from :class:`sskt.dem.Case`."""

    has_content = False
    HEAD = ("section", "key", "type", "unit", "default", "allowed", "meaning")
    WIDTHS = (10, 16, 7, 9, 11, 17, 30)

    def run(self) -> list[nodes.Node]:
        table = nodes.table(classes=["sskt-case-schema"])
        group = nodes.tgroup(cols=len(self.HEAD))
        table += group
        group.extend(nodes.colspec(colwidth=w) for w in self.WIDTHS)
        head = nodes.thead()
        head += nodes.row("", *(_cell(h) for h in self.HEAD))
        body = nodes.tbody()
        for section, key, *rest in case_rows():
            body += nodes.row("", _cell(f"``[{section}]``"), _cell(f"``{key}``"), *(_cell(c) for c in rest))
        group += head
        group += body
        return [table]


class AutoModules(SphinxDirective):
    """``.. sskt-automodules:: PACKAGE`` — an ``automodule`` for the package and each public module in it.

    The list is read from the installed package when the site is built, so a module that is added,
    moved or renamed is documented without editing the page. Option ``:brief:`` names modules shown
    by their docstring only (command-line modules, whose commands are on the command-line page);
    ``:data:`` names the constants documented with the package itself (the public names it defines
    rather than imports from its modules).
    """

    required_arguments = 1
    option_spec = {"brief": lambda arg: [a.strip() for a in (arg or "").split(",") if a.strip()],
                   "data": lambda arg: [a.strip() for a in (arg or "").split(",") if a.strip()],
                   "skip": lambda arg: [a.strip() for a in (arg or "").split(",") if a.strip()],
                   "underline": lambda arg: (arg or "-").strip()[:1]}

    def run(self) -> list[nodes.Node]:
        package = self.arguments[0]
        brief, skip = set(self.options.get("brief", [])), set(self.options.get("skip", []))
        pkg = importlib.import_module(package)
        names = [package]
        if hasattr(pkg, "__path__"):
            names += sorted(m.name for m in pkgutil.iter_modules(pkg.__path__, package + ".")
                            if not m.name.rsplit(".", 1)[1].startswith("_"))
        lines = []
        for name in names:
            if name in skip:
                continue
            title = f"``{name}``"
            lines += [title, self.options.get("underline", "-") * len(title), "", f".. automodule:: {name}"]
            if name == package or name in brief:
                lines.append("   :no-members:")
            lines.append("")
            if name == package:
                for member in self.options.get("data", []):
                    lines += [f".. autodata:: {package}.{member}", ""]
        container = nodes.section()
        nested_parse_with_titles(self.state, StringList(lines, source=package), container)
        return container.children


_FOOT_REF = re.compile(r"\[(\d+)\]_")
_FOOT_DEF = re.compile(r"^(\s*)\.\. \[(\d+)\]")


def _plain_references(app, what, name, obj, options, lines) -> None:
    """Render a numpydoc docstring's ``[1]_`` references and ``.. [1]`` entries as plain text.

    numpydoc numbers the references of every docstring from 1, so a page that documents several
    functions would define the same footnote label many times; as text, ``[1]`` cannot clash.
    """
    indent = None
    for i, line in enumerate(lines):
        m = _FOOT_DEF.match(line)
        if m:
            indent = len(m.group(1))
            lines[i] = f"{m.group(1)}[{m.group(2)}]" + line[m.end():]
            continue
        if indent is not None and line.strip() and len(line) - len(line.lstrip()) > indent:
            lines[i] = " " * indent + line.lstrip()
            continue
        indent = None
        lines[i] = _FOOT_REF.sub(lambda m: f"[{m.group(1)}]", line)


def _import_dotted(path: str):
    """The object a dotted path names (module attributes followed), or None."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _canonical(path: str) -> str | None:
    """Where the object a dotted path names is defined (``sskt.Material`` -> ``sskt.theory.material.Material``).

    An attribute without a ``__qualname__`` of its own (a property, a constant) is looked up on its
    canonical parent.
    """
    obj = _import_dotted(path)
    if obj is None:
        return None
    if inspect.ismodule(obj):
        return obj.__name__
    mod, qual = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if isinstance(mod, str) and isinstance(qual, str) and mod.startswith("sskt"):
        return f"{mod}.{qual}"
    parent, _, attr = path.rpartition(".")
    base = _canonical(parent) if parent else None
    return f"{base}.{attr}" if base else path


def _resolve_public_name(app, env, node, contnode):
    """Resolve references the Python domain cannot, or fail them.

    Objects are documented once, in the module that defines them: a reference through the public
    name they are imported under (``sskt.Material``, ``sskt.dem.load_case``) is sent there. A
    reference to an object that exists in the code but has no entry of its own (a private helper, an
    undocumented constant) is shown as code without a link. A reference to a name the code does not
    have is left unresolved, so that ``nitpicky`` reports it.
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    module, cls = node.get("py:module"), node.get("py:class")
    candidates = [target]
    if module and not target.startswith("sskt"):
        candidates = ([f"{module}.{cls}.{target}"] if cls else []) + [f"{module}.{target}", target]
    domain = env.get_domain("py")
    for cand in candidates:
        if not cand.startswith("sskt"):
            continue
        canonical = _canonical(cand)
        if canonical is None:
            continue
        if canonical != node["reftarget"]:
            found = domain.resolve_any_xref(env, node["refdoc"], app.builder, canonical, node, contnode)
            if found:
                return found[0][1]
        return contnode  # it exists, but has no entry of its own
    return None


_LITERAL = re.compile(r"(``.+?``|`[^`]+`)")


def _escape_bars(app, what, name, obj, options, lines) -> None:
    """Show ``|x|`` (an absolute value in a docstring) as text, not as an RST substitution.

    The docstrings never use substitutions; bars inside math, literals and doctests are left alone.
    """
    in_math = in_doctest = False
    math_indent = 0
    for i, line in enumerate(lines):
        stripped = line.strip()
        indent = len(line) - len(line.lstrip())
        if in_math and stripped and indent <= math_indent:
            in_math = False
        if stripped.startswith(".. math::"):
            in_math, math_indent = True, indent
            continue
        if stripped.startswith(">>>"):
            in_doctest = True
        elif not stripped:
            in_doctest = False
        if in_math or in_doctest or "|" not in line or stripped == "|" or stripped.startswith(("| ", "+-", "+=")):
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if j % 2 else p.replace("|", "\\|") for j, p in enumerate(parts))


_CONVENTIONS = re.compile(r"conventions (§(\d+))")


def _link_conventions(app, what, name, obj, options, lines) -> None:
    """``conventions §N`` in a docstring becomes a link to that section of the conventions page.

    Math, literals and doctests are left alone (the page's sections are the MyST targets ``(sN)=``).
    """
    for i, line in enumerate(lines):
        if "conventions §" not in line or line.lstrip().startswith((">>>", "...", ".. math::")):
            continue
        parts = _LITERAL.split(line)
        lines[i] = "".join(p if j % 2 else _CONVENTIONS.sub(lambda m: f":ref:`conventions {m.group(1)} <s{m.group(2)}>`", p)
                           for j, p in enumerate(parts))


def setup(app):
    app.connect("missing-reference", _resolve_public_name)
    app.add_directive("case-schema", CaseSchema)
    app.add_directive("sskt-automodules", AutoModules)
    app.connect("autodoc-process-docstring", _plain_references)
    app.connect("autodoc-process-docstring", _escape_bars)
    app.connect("autodoc-process-docstring", _link_conventions)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
