"""Golden modelDescription files: what every built FMU of every edition declares, reviewed.

``tests/golden/<edition>/<Name>.xml`` holds the ``modelDescription.xml`` of the FMU ``<Name>``
in each of the four editions (:data:`EDITIONS`: pythonfmu FMI 2.0 and FMI 3.0, native FMI 2.0
and FMI 3.0), in a canonical form:

* masked: the attributes that every build makes anew (:data:`MASKED`: the GUID or
  instantiationToken, generationDateAndTime) read ``masked``; their form is still checked (a
  UUID, an xs:dateTime), so an empty or malformed token fails too;
* canonical: one element per line, two spaces of indentation, the attributes of each element
  in one order (``name``, ``valueReference``, ``index`` first, then alphabetical), comments and
  insignificant whitespace dropped. Elements keep their order (it is meaningful: an FMI 2.0
  variable's index is its position). So two files are equal exactly when their element trees
  are, whatever order a generator writes attributes in.

:func:`compare` explains a difference in two parts: what changed, by name (a variable's
attribute, an output's dependencies resolved to variable names, a capability flag, a unit),
then the unified diff of the canonical texts. After an intended change, regenerate the files
and review them with git::

    python -m tests.golden --update [--fmu-dir DIR]     # rewrite from the built FMUs
    python -m tests.golden [--fmu-dir DIR]              # compare only (exit 1 on a difference)
"""

from __future__ import annotations

import difflib
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from xml.sax.saxutils import escape

__all__ = ["EDITIONS", "GOLDEN_DIR", "MASKED", "REGENERATE", "canonical", "compare",
           "fmu_file", "golden_file", "summary"]

GOLDEN_DIR = Path(__file__).resolve().parent
#: Edition label -> (folder under the FMU folder, what it is).
EDITIONS = {
    "python-fmi2": ("", "pythonfmu edition, FMI 2.0"),
    "python-fmi3": ("fmi3", "pythonfmu3 edition, FMI 3.0"),
    "native-fmi2": ("native", "native edition, FMI 2.0"),
    "native-fmi3": ("native/fmi3", "native edition, FMI 3.0"),
}
_UUID = r"\{?[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}\}?"
_DATE = r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)?"
#: Attributes of fmiModelDescription made anew by every build -> the form they must have.
MASKED = {"guid": _UUID, "instantiationToken": _UUID, "generationDateAndTime": _DATE}
MASK = "masked"
REGENERATE = "python -m tests.golden --update --fmu-dir {fmu_dir}"
HEADER = ('<?xml version="1.0" encoding="UTF-8"?>\n'
          "<!-- golden modelDescription, masked and canonical (tests/golden/__init__.py); after"
          " an intended change, regenerate it as docs/testing.md says -->\n")
_FIRST = ("name", "valueReference", "index")


def fmu_file(fmu_dir: str | Path, edition: str, name: str) -> Path:
    """The built FMU ``name`` of ``edition`` in the FMU folder ``fmu_dir``."""
    return Path(fmu_dir) / EDITIONS[edition][0] / f"{name}.fmu"


def golden_file(edition: str, name: str, golden_dir: Path = GOLDEN_DIR) -> Path:
    return Path(golden_dir) / edition / f"{name}.xml"


def model_description(fmu: str | Path) -> bytes:
    with zipfile.ZipFile(fmu) as zf:
        return zf.read("modelDescription.xml")


def canonical(xml: bytes | str) -> str:
    """The masked, canonical text of a modelDescription (see the module).

    Raises ValueError when a masked attribute is there but not of its form.
    """
    root = ET.fromstring(xml)
    for attr, form in MASKED.items():
        value = root.get(attr)
        if value is None:
            continue
        if not re.fullmatch(form, value):
            raise ValueError(f"fmiModelDescription {attr}={value!r} is not of the form "
                             f"{form} (a masked attribute must still be well-formed)")
        root.set(attr, MASK)
    out: list[str] = []
    _write(root, 0, out)
    return HEADER + "\n".join(out) + "\n"


def _write(el: ET.Element, depth: int, out: list[str]) -> None:
    keys = [k for k in _FIRST if k in el.attrib] + sorted(k for k in el.attrib if k not in _FIRST)
    attrs = "".join(f' {k}="{escape(el.attrib[k], {chr(34): "&quot;", chr(10): "&#10;"})}"'
                    for k in keys)
    pad, text, children = "  " * depth, (el.text or "").strip(), list(el)
    if not children:
        out.append(f"{pad}<{el.tag}{attrs}>{escape(text)}</{el.tag}>" if text
                   else f"{pad}<{el.tag}{attrs} />")
        return
    out.append(f"{pad}<{el.tag}{attrs}>")
    for child in children:
        _write(child, depth + 1, out)
    out.append(f"{pad}</{el.tag}>")


# -- what changed, by name ---------------------------------------------------------------------

def _variables(root: ET.Element) -> list[tuple[str, dict]]:
    """``[(name, attributes)]`` in order; an FMI 2.0 type element's attributes merged in."""
    mv = root.find("ModelVariables")
    out = []
    for var in [] if mv is None else list(mv):
        attrs = {"element": var.tag, **var.attrib}
        for child in var:
            if var.tag == "ScalarVariable":  # FMI 2.0: the type element, <Real start=... />
                attrs.update(type=child.tag, **child.attrib)
            else:  # FMI 3.0: <Dimension>, <Start>, <Alias>
                attrs.update({f"{child.tag}.{k}": v for k, v in child.attrib.items()})
        out.append((attrs.pop("name", "?"), attrs))
    return out


def _structure(root: ET.Element, names: list[str]) -> dict[str, dict]:
    """ModelStructure entries, ``"<kind> <variable>"`` -> attributes, dependencies as names
    (FMI 2.0 refers to variables by index, FMI 3.0 by value reference)."""
    fmi2 = root.get("fmiVersion", "").startswith("2")
    by_vr = {a.get("valueReference"): n for n, a in _variables(root)}

    def who(ref: str) -> str:
        if fmi2:
            k = int(ref) - 1
            return names[k] if 0 <= k < len(names) else f"index {ref}"
        return by_vr.get(ref, f"valueReference {ref}")

    ms = root.find("ModelStructure")
    entries = []  # FMI 2.0: <Outputs><Unknown .../></Outputs>; FMI 3.0: <Output .../>
    for el in [] if ms is None else list(ms):
        entries += [(el.tag, u) for u in el] if len(el) else [(el.tag, el)]
    out = {}
    for kind, el in entries:
        ref = el.get("index" if fmi2 else "valueReference", "?")
        attrs = {k: v for k, v in el.attrib.items() if k not in ("index", "valueReference")}
        if "dependencies" in attrs:
            attrs["dependencies"] = " ".join(who(r) for r in attrs["dependencies"].split())
        out[f"{kind} {who(ref)}"] = attrs
    return out


def _facts(root: ET.Element) -> dict[str, dict]:
    """Every identifiable part of a modelDescription -> its attributes."""
    variables = _variables(root)
    facts = {"fmiModelDescription": dict(root.attrib)}
    for el in root:
        if el.tag in ("ModelVariables", "ModelStructure"):
            continue
        if len(el) == 0 or el.tag in ("CoSimulation", "ModelExchange"):
            facts[el.tag] = {**el.attrib, **{f"{c.tag}.{k}": v for c in el for k, v in
                                             c.attrib.items() if c.tag != "SourceFiles"}}
        for child in el:
            label = child.get("name", str(list(el).index(child)))
            if child.tag == "SourceFiles":
                facts[f"{el.tag} SourceFiles"] = {"files": " ".join(
                    f.get("name", "?") for f in child)}
            elif el.tag != "CoSimulation":
                facts[f"{el.tag} {child.tag} {label}"] = {
                    **child.attrib, **{f"{c.tag}.{k}": v for c in child for k, v in
                                       c.attrib.items()}}
    facts.update({f"variable {n}": a for n, a in variables})
    facts.update({f"ModelStructure {k}": v for k, v in
                  _structure(root, [n for n, _ in variables]).items()})
    facts["variable order"] = {"names": " ".join(n for n, _ in variables)}
    return facts


def summary(golden: str, built: str) -> list[str]:
    """What differs between two canonical texts, one line per changed part, by name."""
    old, new = _facts(ET.fromstring(golden)), _facts(ET.fromstring(built))
    a, b = (facts.pop("variable order")["names"].split() for facts in (old, new))
    lines = []  # an order change alone (an added or removed variable is named below)
    if a != b and set(a) == set(b):
        lines.append(f"variable order: {' '.join(a)} -> {' '.join(b)}")
    for key in list(old) + [k for k in new if k not in old]:
        if key not in new:
            lines.append(f"{key}: removed")
        elif key not in old:
            lines.append(f"{key}: added ({_attrs(new[key])})")
        elif old[key] != new[key]:
            for attr in list(old[key]) + [a for a in new[key] if a not in old[key]]:
                a, b = old[key].get(attr), new[key].get(attr)
                if a != b:
                    lines.append(f"{key}: {attr} {_show(a)} -> {_show(b)}")
    return lines


def _attrs(d: dict) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in d.items())


def _show(value: str | None) -> str:
    return "(absent)" if value is None else repr(value)


def compare(fmu: str | Path, edition: str, name: str, *, golden_dir: Path = GOLDEN_DIR,
            fmu_dir: str | Path = "DIR", context: int = 3) -> str | None:
    """None when the FMU file's modelDescription is its golden file; else why not, readably:
    the FMU and edition, what changed by name, the unified diff and how to regenerate."""
    expected = golden_file(edition, name, golden_dir)
    what = f"{name} ({EDITIONS[edition][1]}, {fmu})"
    regenerate = ("after an intended change, regenerate and review: "
                  + REGENERATE.format(fmu_dir=fmu_dir) + " && git diff tests/golden")
    try:
        built = canonical(model_description(fmu))
    except (ValueError, ET.ParseError, KeyError, zipfile.BadZipFile) as exc:
        return f"{what}: its modelDescription.xml cannot be compared: {exc}"
    if not expected.is_file():
        return f"{what}: no golden file {expected}; {regenerate}"
    golden = expected.read_text(encoding="utf-8")
    if golden == built:
        return None
    diff = difflib.unified_diff(golden.splitlines(), built.splitlines(), n=context,
                                fromfile=f"golden {edition}/{name}.xml",
                                tofile=f"built {what}", lineterm="")
    changes = summary(golden, built) or ["(only the text differs)"]
    return "\n".join([f"{what}: modelDescription.xml differs from its golden file {expected}",
                      "what changed:", *(f"  {c}" for c in changes), *diff, regenerate])
