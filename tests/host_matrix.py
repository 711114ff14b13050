"""What each host shows a user of an MBSS FMU's error: a probe, run by hand (not a test).

    python tests/host_matrix.py [--fmu-dir dist] [--fmusim PATH] [--hosts fmpy-cli,...]

For every host (fmpy CLI, fmpy API, the C host fmusim, libcosim, Ecos, a container FMU run by
``fmpy simulate``), edition (python and native, FMI 2 and FMI 3) and error kind of
tests/fmu_error_hosts.py (a design error, a non-finite input, a start below the magnet face),
it runs the FMU in a fresh subprocess in the host's default mode (logging off, default
callbacks and log levels) and prints a Markdown table of what reached the terminal: where the
reason appeared (the FMU's own standard-error line, or the host's log), and how the run ended.
docs/reliability.md ("What each host shows") is its output.  The API hosts run in a child
process of this script (``--child``), so a crash is seen as one.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.fmu_error_hosts import (  # noqa: E402
    EDITIONS,
    ERROR_KINDS,
    STEP,
    STOP,
    csv_rows,
    fmu_path,
    fmusim,
    host_env,
    run_fmpy_cli,
    run_fmusim,
)

HOSTS = ("fmpy-cli", "fmpy-api", "fmusim", "libcosim", "ecos", "container")
SUFFIX = "MBSS_FMU_STDERR=0 hides these lines]"
N_STEPS = round(STOP / STEP)


# -- the API hosts, each in a child process -----------------------------------------------------

def child_fmpy_api(path: Path, start: dict) -> str:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    v3 = md.fmiVersion.startswith("3")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = (FMU3Slave if v3 else FMU2Slave)(
        guid=md.guid, unzipDirectory=extract(str(path)), instanceName="probe",
        modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate()  # logging off, fmpy's default logger
    call = "instantiate"
    try:
        call = "enterInitializationMode"
        if v3:
            fmu.enterInitializationMode(startTime=0.0)
            fmu.setFloat64([vr[k] for k in start], [float(x) for x in start.values()])
        else:
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.setReal([vr[k] for k in start], [float(x) for x in start.values()])
        call = "exitInitializationMode"
        fmu.exitInitializationMode()
        for k in range(N_STEPS):
            call = f"doStep {k + 1}"
            result = fmu.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
            if v3 and result[1]:
                return f"{call}: terminateSimulation"
            if not v3 and result:  # fmpy 0.3 returns the status of an fmi2Discard
                return f"{call}: status {result}"
        return f"{N_STEPS} steps OK"
    except Exception as exc:  # noqa: BLE001 - what the host's user gets
        return f"{call} raised {type(exc).__name__} ({exc})"
    finally:
        fmu.freeInstance()


def child_libcosim(path: Path, start: dict) -> str:
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    vr = {v.name: v.valueReference for v in read_model_description(str(path)).modelVariables}
    ex = CosimExecution.from_step_size(step_size=round(STEP * 1e9))
    index = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="probe"))
    if index < 0:
        return "add_local_slave failed"
    for name, value in start.items():
        if not ex.real_initial_value(index, vr[name], float(value)):
            return f"real_initial_value({name}) refused"
    ok = ex.step(N_STEPS)
    return f"step({N_STEPS}) -> {ok}"


def child_ecos(path: Path, start: dict) -> str:
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    structure = EcosSimulationStructure()
    structure.add_model("probe", str(path))
    structure.add_parameter_set("probe", {f"probe::{k}": float(v) for k, v in start.items()})
    with EcosSimulation(structure=structure, step_size=STEP) as sim:
        if not sim.init(parameter_set="probe"):
            return f"init -> False ({EcosLib.get_last_error()})"
        ok = sim.step_until(STOP)
        sim.terminate()
        return f"init OK; step_until -> {ok}"


CHILDREN = {"fmpy-api": child_fmpy_api, "libcosim": child_libcosim, "ecos": child_ecos}


def _child_process(host: str, path: Path, kind_name: str):
    import subprocess

    args = [sys.executable, __file__, "--child", host, str(path), kind_name]
    env = host_env()
    env.pop("LD_PRELOAD", None)  # a Python host
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)


# -- the container: one FMU inside fmu-manipulation-toolbox's container, run by fmpy simulate --

def container_of(path: Path, kind, tmp: Path) -> tuple[Path, dict]:
    """A container of the FMU alone, the kind's parameters as its start values, its inputs
    exposed (so the host sets the non-finite input), its outputs exposed."""
    import shutil

    from fmpy import read_model_description
    from fmu_manipulation_toolbox.assembly import AssemblyNode

    md = read_model_description(str(path))
    shutil.copyfile(path, tmp / "m.fmu")
    node = AssemblyNode("probe_container.fmu", step_size=STEP, auto_link=False,
                        auto_input=False, auto_output=False)
    node.add_fmu("m.fmu")
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    host_start = {}
    for name, value in kind.start.items():
        if name in inputs:
            host_start[name] = value
        else:
            node.add_start_value("m.fmu", name, value)
    for name in sorted(inputs):
        node.add_input(name, "m.fmu", name)
    for v in md.modelVariables:
        if v.causality == "output" and v.type == "Real":
            node.add_output("m.fmu", v.name, v.name)
    node.make_fmu(tmp)
    return tmp / node.name, host_start


# -- one cell -------------------------------------------------------------------------------------

def probe(host: str, edition: str, kind, folder: Path, exe: Path | None) -> str:
    path = fmu_path(folder, edition, kind.fmu)
    with tempfile.TemporaryDirectory(prefix="mbss-matrix-") as tmp:
        out = Path(tmp) / "out.csv"
        note = ""
        if host == "fmpy-cli":
            proc = run_fmpy_cli(path, kind.start, out)
        elif host == "fmusim":
            if exe is None:
                return "fmusim not found"
            proc = run_fmusim(exe, path, kind.start, out)
        elif host == "container":
            if EDITIONS[edition][1] == 3:
                return "n/a (the toolbox's containers embed FMI 2.0 FMUs)"
            try:
                container, start = container_of(path, kind, Path(tmp))
            except Exception as exc:  # noqa: BLE001 - reported in the table
                return f"container not built: {type(exc).__name__}: {exc}"
            proc = run_fmpy_cli(container, start, out)
        else:
            proc = _child_process(host, path, kind.name)
            note = next((line[9:] for line in proc.stdout.splitlines()
                         if line.startswith("OUTCOME: ")), "")
            if proc.returncode < 0 and _child_process(host, path, "").returncode < 0:
                return (f"n/a: {host} crashes (signal {-proc.returncode}) running this FMU "
                        "with valid parameters too")
        return cell(proc, kind, note, out, host)


def cell(proc, kind, note: str, out: Path, host: str) -> str:
    lines = (proc.stdout + proc.stderr).splitlines()
    ours = [x for x in lines if kind.reason in x and x.endswith(SUFFIX)]
    theirs = [x for x in lines if kind.reason in x and not x.endswith(SUFFIX)]
    where = ("FMU's stderr line" if ours else "") + (" + " if ours and theirs else "") + (
        "host log" if theirs else "")
    shown = f"reason: {where}" if where else "**reason not shown**"
    code = proc.returncode
    end = f"crash (signal {-code})" if code < 0 else f"exit {code}"
    if host in CHILDREN and code >= 0:
        end = ""  # the child's own exit status says nothing of the host's
    if "Traceback" in proc.stderr:
        end += " (traceback)"
    if host in ("fmpy-cli", "fmusim", "container"):
        end += f", {csv_rows(out)} rows"
    if note:
        end += f"; {note}" if end else note
    return f"{shown}; {end}"


def table(hosts, folder: Path, exe: Path | None) -> str:
    head = ["host", "edition", *(k.name for k in ERROR_KINDS)]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for host in hosts:
        for edition in EDITIONS:
            cells = [probe(host, edition, k, folder, exe).replace("|", "/") for k in ERROR_KINDS]
            rows.append(f"| {host} | {edition} | " + " | ".join(cells) + " |")
            print(rows[-1], file=sys.stderr, flush=True)
    return "\n".join(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", default=str(ROOT / "dist"))
    parser.add_argument("--fmusim", default=None, help="the fmusim executable")
    parser.add_argument("--hosts", default=",".join(HOSTS))
    parser.add_argument("--child", nargs=3, metavar=("HOST", "FMU", "KIND"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        host, path, kind_name = args.child  # kind "": valid parameters (the control run)
        start = next((k.start for k in ERROR_KINDS if k.name == kind_name), {})
        print(f"OUTCOME: {CHILDREN[host](Path(path), start)}", flush=True)
        return 0
    exe = Path(args.fmusim) if args.fmusim else fmusim()
    print(table(args.hosts.split(","), Path(args.fmu_dir), exe))
    return 0


if __name__ == "__main__":
    sys.exit(main())
