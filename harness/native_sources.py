"""What the native (C) edition of an FMU is made of, generated from the one registry.

The native FMUs (``fmu_src/native/``: the shared FMI glue, the numerics and one model file per
FMU, ``models/<Name>.c``) have exactly the interface of the pythonfmu editions, by
construction: their model description is the one the pythonfmu build writes for the same slave
class (:func:`model_description`: pythonfmu's or pythonfmu3's ``to_xml`` of the registry's
slave, completed by :mod:`harness.build` / :mod:`harness.build_fmi3` with units, starts and the
ModelStructure), with the native capability flags and source files; the C variable table
``<Name>_vars.h`` (:func:`variables_header`) is written from the same ``VARIABLES``.

Everything here is text; :mod:`harness.native_build` compiles and packs it.
"""

from __future__ import annotations

import html
import uuid
from pathlib import Path
from xml.etree import ElementTree as ET

from .build import EDITIONS
from .errors import FMUBuildError
from .registry import FMU_SOURCES, SOURCE_DIR, FMUSource

__all__ = ["GENERATION_TOOL", "NATIVE_DIR", "build_description", "documentation",
           "fmu_header", "instantiation_token", "model_description", "native_names",
           "no_native_line", "source_files",
           "variables_header"]

#: The C sources of the native editions (package data of mbss).
NATIVE_DIR = SOURCE_DIR / "native"
GENERATION_TOOL = "mbss native edition (C99, FMI glue of fmu_src/native)"
#: The glue every native FMU compiles (in this order), then its numerics and models.
_GLUE = ("mbss_glue.c", "mbss_access.c")
_FRONT = {2: ("fmi2_glue.c",), 3: ("fmi3_glue.c", "fmi3_refusals.c")}
_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
            3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: FMI version -> the native capability flags of ``<CoSimulation>`` (the pythonfmu editions'
#: variables, not their flags; FMI 3: hasEventMode absent, i.e. false).
CAPABILITIES = {
    2: {"needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"},
    3: {"needsExecutionTool": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true", "canSerializeFMUState": "true",
        "providesDirectionalDerivatives": "false", "providesAdjointDerivatives": "false",
        "providesPerElementDependencies": "false",
        "canHandleVariableCommunicationStepSize": "true", "maxOutputDerivativeOrder": "0",
        "providesIntermediateUpdate": "false", "canReturnEarlyAfterIntermediateUpdate": "false",
        "providesEvaluateDiscreteStates": "false"},
}


def instantiation_token(name: str) -> str:
    """A fresh GUID / instantiationToken for one build of ``name`` (binary and XML share it)."""
    return "{" + str(uuid.uuid5(uuid.uuid4(), name)) + "}"


def model_files(name: str) -> list[Path]:
    """The model sources of FMU ``name``: ``models/<NATIVE_MODEL>`` (what its model class
    declares) and the shared ``models/mbss_*`` files (its helpers), then
    ``mbss_numerics.{c,h}``; FMUBuildError if it declares none or the file is missing."""
    models = NATIVE_DIR / "models"
    declared = FMU_SOURCES[name].properties["NATIVE_MODEL"]
    if declared is None:
        raise FMUBuildError(no_native_line(name))
    own = models / declared
    if not own.is_file():
        raise FMUBuildError(f"{name}: no native model {own.relative_to(SOURCE_DIR.parent)}; "
                            f"expected one C file per FMU of the registry in fmu_src/native/"
                            f"models/")
    shared = sorted(p for p in models.glob("mbss_*.[ch]"))
    numerics = sorted(NATIVE_DIR.glob("mbss_numerics.[ch]"))
    return [own, *shared, *numerics]


def source_files(name: str, version: int) -> dict[str, Path | None]:
    """``{file name in sources/: path}`` of the edition (None: generated, see
    :func:`generated_sources`); every file flat in ``sources/`` so that a host compiling it
    needs only ``-I sources`` (what fmpy's ``compile_platform_binary`` gives)."""
    files: dict[str, Path | None] = {}
    for stem in (*_FRONT[version], *_GLUE, "mbss_glue.h", "mbss_model.h"):
        files[stem] = NATIVE_DIR / stem
    for header in _HEADERS[version]:
        files[header] = NATIVE_DIR / "include" / header
    files["LICENSE-fmi-headers.txt"] = NATIVE_DIR / "include" / "LICENSE.txt"
    for path in model_files(name):
        files[path.name] = path
    files[f"{name}_vars.h"] = None
    files["mbss_fmu.h"] = None
    return files


def compiled(files: dict[str, Path | None]) -> list[str]:
    """The C files among ``files`` (what a host compiles), in their order."""
    return [n for n in files if n.endswith(".c")]


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(value) -> str:
    if value is None:
        return "0.0"
    if isinstance(value, bool):
        return "1.0" if value else "0.0"
    text = repr(float(value))
    if text in ("inf", "-inf", "nan"):
        raise FMUBuildError(f"start value {text}: the tables hold finite starts only")
    return text


_TYPES = {"Real": "MBSS_REAL", "Boolean": "MBSS_BOOLEAN"}
_CAUSALITIES = {"parameter": "MBSS_PARAMETER", "calculatedParameter": "MBSS_CALCULATED",
                "input": "MBSS_INPUT", "output": "MBSS_OUTPUT"}


def variables_header(source: FMUSource) -> str:
    """``<Name>_vars.h``: the variable table of ``source``'s model in C (mbss_model.h says how
    a model file includes it), in value-reference order as the pythonfmu editions."""
    variables = source.model_class().VARIABLES
    lines = [f"/* {source.name}_vars.h: generated by mbss build (harness/native_sources.py) "
             f"from the registry's", f" * {source.name}.VARIABLES; do not edit. Include it once, "
             "after #define MBSS_DATA <the model's data struct>. */",
             f"#ifndef {source.name.upper()}_VARS_H", f"#define {source.name.upper()}_VARS_H",
             "#include <stddef.h>", '#include "mbss_model.h"', "#ifndef MBSS_DATA",
             "#error define MBSS_DATA, the data struct of the model, before including this file",
             "#endif", f"#define MBSS_IDENTIFIER {_c_string(source.name)}",
             f"#define MBSS_N_VARIABLES {len(variables)}", "enum {"]
    lines += [f"    MBSS_VR_{v.name} = {vr}," for vr, v in enumerate(variables)]
    lines += ["};", "static const MbssVariable mbss_variables[MBSS_N_VARIABLES] = {"]
    for vr, var in enumerate(variables):
        if var.kind not in _TYPES or var.causality not in _CAUSALITIES:
            raise FMUBuildError(f"{source.name}: variable {var.name} ({var.kind}, "
                                f"{var.causality}) has no native counterpart")
        lines.append(f"    {{{_c_string(var.name)}, {vr}, {_TYPES[var.kind]}, "
                     f"{_CAUSALITIES[var.causality]}, {_c_double(var.start)}, "
                     f"offsetof(MBSS_DATA, {var.name})}},")
    lines += ["};", "#endif", ""]
    return "\n".join(lines)


def fmu_header(name: str, token: str) -> str:
    """``mbss_fmu.h``: what the glue of this FMU's build needs to know (its token)."""
    return "\n".join([
        f"/* mbss_fmu.h: generated by mbss build for {name}; do not edit. */",
        "#ifndef MBSS_FMU_H", "#define MBSS_FMU_H",
        f"#define MBSS_INSTANTIATION_TOKEN {_c_string(token)}", "#endif", ""])


def generated_sources(source: FMUSource, token: str) -> dict[str, str]:
    return {f"{source.name}_vars.h": variables_header(source),
            "mbss_fmu.h": fmu_header(source.name, token)}


def model_description(source: FMUSource, version: int, token: str) -> bytes:
    """The native edition's modelDescription.xml: the pythonfmu edition's (the same slave
    class, its builder's ``to_xml`` completed as :mod:`harness.build` completes it) with the
    native capability flags, token, generation tool and (FMI 2) ``SourceFiles``."""
    edition = EDITIONS[version]
    slave = source.slave_class(version)(instance_name="build",
                                        resources=str(source.script.parent))
    xml = ET.tostring(slave.to_xml(edition.options), encoding="UTF-8", xml_declaration=True)
    root = ET.fromstring(edition.completion()(xml, slave))
    root.set("guid" if version == 2 else "instantiationToken", token)
    root.set("generationTool", GENERATION_TOOL)
    cosim = root.find("CoSimulation")
    cosim.attrib.clear()
    cosim.set("modelIdentifier", source.name)
    cosim.attrib.update(CAPABILITIES[version])
    for child in list(cosim):
        cosim.remove(child)
    if version == 2:
        files = ET.SubElement(cosim, "SourceFiles")
        for name in compiled(source_files(source.name, 2)):
            ET.SubElement(files, "File", {"name": name})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_description(name: str) -> bytes:
    """FMI 3's ``sources/buildDescription.xml``: one C99 source file set, no definitions."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = ET.SubElement(root, "BuildConfiguration", {
        "modelIdentifier": name, "description": f"{name}: the native mbss FMU, C99 and libm"})
    files = ET.SubElement(config, "SourceFileSet", {"language": "C99"})
    for file in compiled(source_files(name, 3)):
        ET.SubElement(files, "SourceFile", {"name": file})
    ET.SubElement(config, "Library", {"name": "m"})
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def documentation(source: FMUSource, version: int, xml: bytes) -> str:
    """``documentation/index.html``: what the FMU is, how it is built, its variables."""
    root = ET.fromstring(xml)
    rows = []
    for var in root.find("ModelVariables"):
        typed = next(iter(var), None) if version == 2 else var
        unit = (typed.get("unit") if typed is not None else None) or ""
        start = (typed.get("start") if typed is not None else None) or ""
        rows.append("<tr>" + "".join(f"<td>{html.escape(str(x))}</td>" for x in (
            var.get("name"), var.get("valueReference"), var.get("causality"),
            var.get("variability"), unit, start, var.get("description", ""))) + "</tr>")
    doc = source.model_class().__doc__ or ""
    description = root.get("description", "")
    return "\n".join([
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{source.name} (mbss, native, FMI {version}.0)</title></head><body>",
        f"<h1>{source.name}</h1>", f"<p>{html.escape(description)}</p>",
        f"<p>An FMI {version}.0 co-simulation FMU of mbss, the magnetic ball suspension "
        "system, in its <em>native</em> edition: plain C99 over the C library and libm, no "
        "Python or other run time needed. It has exactly the variables of the pythonfmu "
        "edition of the same name. <code>sources/</code> holds everything needed to compile "
        "it (" + ("<code>sources/buildDescription.xml</code>" if version == 3 else
                  "the <code>SourceFiles</code> of the model description") +
        "): for example <code>cc -std=c99 -O2 -shared -fPIC -Isources sources/*.c -lm</code>."
        "</p>", f"<pre>{html.escape(doc.strip())}</pre>",
        "<h2>Variables</h2>", "<table border=\"1\"><tr><th>name</th><th>value reference</th>"
        "<th>causality</th><th>variability</th><th>unit</th><th>start</th>"
        "<th>description</th></tr>", *rows, "</table>",
        "<p>Licence: MIT (mbss); the FMI headers in sources/ are BSD-2-Clause (Modelica "
        "Association), see <code>sources/LICENSE-fmi-headers.txt</code>.</p>",
        "</body></html>", ""])


def native_names() -> list[str]:
    """The FMUs of the registry whose model class declares a native model (NATIVE_MODEL); the
    others have no native edition."""
    return [n for n, s in FMU_SOURCES.items() if s.properties["NATIVE_MODEL"] is not None]


def no_native_line(name: str) -> str:
    """The note for an FMU without a native edition."""
    return (f"{name}: no native edition (its model class declares NATIVE_MODEL = None, the "
            "name of its C model in fmu_src/native/models/)")
