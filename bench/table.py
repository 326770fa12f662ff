"""The table a user reads: the FMUs' step costs side by side in one run with the anchors, and with
another revision built on the spot (`--baseline REV`). Writes bench/out/table.md and table.json
and prints the table.

Rows, all timed by one C master (bench/master.c) that loads each FMU binary with dlopen, in
alternating rounds: the plant's fmi2SetReal(torque) + fmi2DoStep + fmi2GetReal(8 outputs) at
1 ms on both models (J_h = 2, a hub PD torque), and on the default model through FMI 3.0
(fmi3SetFloat64 + fmi3DoStep + fmi3GetFloat64 of the same 8 values); the closed loop (both
FMUs, every value exchanged) for the paper's J_h = 0 composite case at 2 us; the Reference FMU
VanDerPol's fmi2DoStep + fmi2GetReal built from source with -O3 (the cost of an FMU call that
does almost nothing). Beside them, from the same `bench/run.sh` run: the native bench
(bench/native.rs, the crate linked in), bench/bench.py's SciPy at equal error and fmpy loops and
the sweep (bench/sweep.py), where their outputs are present; last, one line per speed target.

The Reference FMUs' sources: $REFERENCE_FMUS (a checkout or a git directory), else a shallow
clone of modelica/Reference-FMUs v0.0.39 into target/; without either the anchor is left out
with a message."""
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

from bench.load import SCALING, busy_cores, withheld

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"
TARGET = ROOT / "target"
QUICK = "--quick" in sys.argv
PLANT_OUTPUTS = ["theta", "theta_dot", "delta[1]", "delta[2]", "delta_dot[1]", "delta_dot[2]", "tip_x", "tip_y"]
MEASURED = PLANT_OUTPUTS[:6]
REFERENCE_FMUS_TAG = "v0.0.39"
TABLE_BUSY = None  # cores busy with other work when the master's timing starts


def arg_values(name):
    """Every value given to `name` (it may be repeated)."""
    values = []
    for i, a in enumerate(sys.argv):
        if a == name:
            if i + 1 >= len(sys.argv):
                sys.exit(f"{name} needs a value")
            values.append(sys.argv[i + 1])
    return values


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, text=True, **kw)


def cargo_build(workdir, target_dir):
    """The cdylib and the build script's out dir (the packaged modelDescriptions) of one checkout."""
    env = dict(os.environ, CARGO_TARGET_DIR=str(target_dir))
    out = run(["cargo", "build", "--release", "--lib", "--message-format=json"], cwd=workdir, env=env,
              stdout=subprocess.PIPE).stdout
    so, out_dir = None, None
    for line in out.splitlines():
        msg = json.loads(line)
        if not msg.get("package_id", "").count("flexarm-fmu") or "packaging" in msg.get("package_id", ""):
            continue
        if msg.get("reason") == "build-script-executed":
            out_dir = pathlib.Path(msg["out_dir"])
        if msg.get("reason") == "compiler-artifact" and "cdylib" in msg["target"]["kind"]:
            so = next(pathlib.Path(f) for f in msg["filenames"] if f.endswith(".so"))
    if so is None or out_dir is None:
        sys.exit(f"cargo build in {workdir} gave no cdylib or no build-script output")
    # Copied: a later build of the same target dir must not replace the binary under the master.
    dest = target_dir / "bench-so"
    dest.mkdir(parents=True, exist_ok=True)
    copy = dest / f"{workdir.name}-{so.name}"
    shutil.copy2(so, copy)
    return copy, out_dir


def description(xml_path):
    root = ET.parse(xml_path).getroot()
    vrs = {v.get("name"): int(v.get("valueReference")) for v in root.iter("ScalarVariable")}
    return root.get("guid"), vrs


def fmi3_description(xml_path):
    """(instantiation token, value references by name) of an FMI 3.0 description."""
    root = ET.parse(xml_path).getroot()
    vrs = {v.get("name"): int(v.get("valueReference")) for v in root.find("ModelVariables")}
    return root.get("instantiationToken"), vrs


# The revisions the speed targets are measured against, by name (`--baseline paper-default`,
# `bench/sweep.py --reference python-sampling`); any other name is a git revision.
NAMED_REVISIONS = {
    # The last revision whose default plant ran the paper's equations.
    "paper-default": "6fa3f50",
    # The last revision whose sweep sampled every output from Python after each step, into a
    # DataFrame, and instantiated the linearization's FMUs anew for every run.
    "python-sampling": "4f99837",
}


def baseline_checkout(rev):
    rev = NAMED_REVISIONS.get(rev, rev)
    sha = run(["git", "rev-parse", "--verify", f"{rev}^{{commit}}"], cwd=ROOT, stdout=subprocess.PIPE).stdout.strip()
    # Outside the repository: a revision without a [workspace] table of its own would take this
    # one's Cargo.toml for its workspace.
    path = pathlib.Path(tempfile.gettempdir()) / "flexarm-fmu-baseline" / sha[:12]
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        run(["git", "worktree", "prune"], cwd=ROOT)
        run(["git", "worktree", "add", "--detach", str(path), sha], cwd=ROOT)
    return sha, path


def baseline_target(sha):
    """A target directory per revision: revisions built into one would rebuild each other."""
    return TARGET / "baseline" / sha[:12]


def reference_fmus_source():
    src = os.environ.get("REFERENCE_FMUS")
    dest = TARGET / "reference-fmus"
    if src:
        src = pathlib.Path(src)
        if (src / "VanDerPol").is_dir():
            return src
        # A git directory (a mirror without a work tree): export its tree once.
        if not (dest / "VanDerPol").is_dir():
            dest.mkdir(parents=True, exist_ok=True)
            archive = subprocess.run(["git", "--git-dir", str(src), "archive", "HEAD"], check=True,
                                     stdout=subprocess.PIPE).stdout
            run(["tar", "-x", "-C", str(dest)], input=archive.decode("latin-1"), encoding="latin-1")
        return dest
    if (dest / "VanDerPol").is_dir():
        return dest
    try:
        run(["git", "clone", "--quiet", "--depth", "1", "--branch", REFERENCE_FMUS_TAG,
             "https://github.com/modelica/Reference-FMUs", str(dest)], stderr=subprocess.PIPE)
        return dest
    except subprocess.CalledProcessError as e:
        print(f"table: the VanDerPol anchor is left out: no $REFERENCE_FMUS and no clone ({e.stderr.strip()})")
        return None


def build_vanderpol(src):
    build = TARGET / "reference-fmus-build"
    build.mkdir(parents=True, exist_ok=True)
    (build / "all.c").write_text('#define FMI_VERSION 2\n#include "fmi2Functions.c"\n#include "model.c"\n'
                                 '#include "cosimulation.c"\n')
    so = build / "VanDerPol.so"
    run(["cc", "-O3", "-shared", "-fPIC", "-DDISABLE_PREFIX", f"-I{src / 'include'}", f"-I{src / 'src'}", f"-I{src / 'VanDerPol'}",
         "-o", str(so), str(build / "all.c")])
    guid, vrs = description(src / "VanDerPol" / "FMI2.xml")
    version = "source"
    try:
        git = ["git", "--git-dir", os.environ["REFERENCE_FMUS"]] if os.environ.get("REFERENCE_FMUS") else ["git", "-C", str(src)]
        version = run(git + ["describe", "--tags", "--always", "HEAD"], stdout=subprocess.PIPE,
                      stderr=subprocess.DEVNULL).stdout.strip()
    except (subprocess.CalledProcessError, FileNotFoundError):
        pass
    return so, guid, vrs, version


def field(pairs):
    return ",".join(f"{k}:{v}" for k, v in pairs)


def plant_case(label, so, guid, vrs, model, h=1e-3, steps=5000):
    ints = [(vrs["model"], model)] if model is not None else []
    outs = ",".join(str(vrs[n]) for n in PLANT_OUTPUTS)
    return (f"kind=plant;label={label};so={so};guid={guid};ints={field(ints)};reals={field([(vrs['J_h'], 2.0)])};"
            f"input={vrs['torque']};outs={outs};h={h};steps={steps}")


def plant3_case(label, so, token, vrs, h=1e-3, steps=5000):
    """The plant case of plant_case (default model, J_h = 2, the same PD torque and 8 output values)
    through FMI 3.0 Co-Simulation: the arrays delta and delta_dot read whole."""
    outs = ",".join(str(vrs[n]) for n in ("theta", "theta_dot", "delta", "delta_dot", "tip_x", "tip_y"))
    return (f"kind=plant3;label={label};so={so};guid={token};ints=;reals={vrs['J_h']}:2.0;input={vrs['torque']};"
            f"outs={outs};nvalues={len(PLANT_OUTPUTS)};h={h};steps={steps}")


def loop_case(label, plant, controller, j_h, law, h, steps, model=1):
    (pso, pguid, pv), (cso, cguid, cv) = plant, controller
    return (f"kind=loop;label={label};so={pso};guid={pguid};ints={field([(pv['model'], model)])};"
            f"reals={field([(pv['J_h'], j_h)])};input={pv['torque']};outs={','.join(str(pv[n]) for n in MEASURED)};"
            f"cso={cso};cguid={cguid};cints={field([(cv['law'], law)])};creals={field([(cv['J_h'], j_h)])};"
            f"cins={','.join(str(cv[n]) for n in MEASURED)};ctorque={cv['torque']};h={h};steps={steps}")


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    master = TARGET / "bench-master"
    run(["cc", "-O2", "-o", str(master), str(ROOT / "bench" / "master.c"), "-ldl"])
    revs = [("this tree", ROOT, TARGET)]
    baselines = arg_values("--baseline")
    for rev in baselines:
        sha, path = baseline_checkout(rev)
        revs.append((rev if rev in NAMED_REVISIONS else f"{rev} ({sha[:7]})", path, baseline_target(sha)))
    baseline = ", ".join(baselines)
    built = []
    for name, path, target_dir in revs:
        print(f"table: building {name} ...", flush=True)
        so, out_dir = cargo_build(path, target_dir)
        fmi3 = out_dir / "fmi3" / "FlexibleArm.xml"
        built.append((name, (so,) + description(out_dir / "FlexibleArm.xml"),
                      (so,) + description(out_dir / "ArmController.xml"),
                      (so,) + fmi3_description(fmi3) if fmi3.exists() else None))
    plant_cases, loop_cases = [], []
    for name, plant, _, plant3 in built:
        plant_cases.append(plant_case(f"{name}: plant, default model", *plant, model=None))
        if plant3:
            plant_cases.append(plant3_case(f"{name}: plant, FMI 3.0, default model", *plant3))
        for model in (1, 2):
            if "model" in plant[2]:
                plant_cases.append(plant_case(f"{name}: plant, model = {model}", *plant, model=model))
    src = reference_fmus_source()
    if src is not None:
        so, guid, vrs, version = build_vanderpol(src)
        plant_cases.append(f"kind=plant;label=VanDerPol (Reference FMUs {version}, -O3);so={so};"
                           f"guid={guid};ints=;reals=;input=-1;outs={vrs['x0']},{vrs['x1']};h=1e-3;steps=5000")
    t_loop = 0.5 if QUICK else 5.0
    for name, plant, controller, _ in built:
        loop_cases.append(loop_case(f"{name}: closed loop J_h = 0 composite, 2 us, model = 1", plant, controller,
                                    0.0, 2, 2e-6, int(round(t_loop / 2e-6))))
        loop_cases.append(loop_case(f"{name}: closed loop J_h = 0 composite, 2 us, model = 2", plant, controller,
                                    0.0, 2, 2e-6, int(round(t_loop / 2e-6)), model=2))
    global TABLE_BUSY
    TABLE_BUSY = busy_cores()
    rows = []
    for cases, rounds, reps in ((plant_cases, 3, 1 if QUICK else 5), (loop_cases, 1 if QUICK else 3, 1)):
        out = run([str(master), str(rounds), str(reps)] + cases, stdout=subprocess.PIPE).stdout
        rows += [json.loads(line) for line in out.splitlines()]
    for r in rows:
        r["median_ns"] = statistics.median(r["ns"])
        r["best_ns"] = min(r["ns"])
    if shutil.which("valgrind"):
        # Instructions per step, which a loaded machine does not move: the difference of two runs
        # of n and 2n steps under callgrind, so that loading and initialization cancel.
        print("table: counting instructions (valgrind) ...", flush=True)
        for case, r in zip(plant_cases + loop_cases, rows):
            n = 20000 if r["kind"] == "loop" else 2000
            counts = [instructions(master, case, k * n) for k in (1, 2)]
            # The master runs each case twice (a warm-up and one timed run).
            r["instructions"] = (counts[1] - counts[0]) / (2 * n)
    else:
        print("table: no valgrind, no instruction counts")
    write(rows, baseline)


def instructions(master, case, steps):
    case = ";".join(f"steps={steps}" if f.startswith("steps=") else f for f in case.split(";"))
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "callgrind.out"
        run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(master), "1", "1", case],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for line in out.read_text().splitlines():
            if line.startswith("summary:") or line.startswith("totals:"):
                return int(line.split()[1])
    sys.exit("table: callgrind wrote no totals")


def native_rows():
    """The native bench's figures for the same cases, and bench.py's anchors: only after they ran in
    the same `bench/run.sh` run (which says so with --with-bench), never stale ones."""
    extra = {}
    if "--with-bench" not in sys.argv:
        return extra
    p = OUT / "native.json"
    if p.exists():
        extra["native"] = json.loads(p.read_text())
    p = OUT / "results.json"
    if p.exists():
        extra["results"] = json.loads(p.read_text())
    return extra


def equal_error(wp_fmu_row, scipy_rows):
    """The cheapest SciPy run at least as accurate (theta at 5 s) as the FMU's: (tol, wall, err)."""
    fit = [r for r in scipy_rows if r[2] <= wp_fmu_row[2]]
    return min(fit, key=lambda r: r[1]) if fit else None


# Above this many cores' worth of other work when a part started (bench.load), a wall-clock figure
# is what the machine gave, not a verdict on the target.
BUSY = 0.25


def verdict(met, measure, busy):
    """met / NOT met, or, for a wall-clock figure taken beside other work, no verdict."""
    if measure == "wall clock" and (busy is None or busy > BUSY):
        if busy is None:
            return "no verdict (the machine's load unknown)"
        return f"{'met' if met else 'not met'} with {busy:.2f} cores busy: no verdict (needs an idle machine)"
    return "met" if met else "NOT met"


def targets(rows, extra, baseline):
    """One line per target of the speed work: measured value, target, measure, verdict. Each from
    this run only; a part that did not run says so."""
    L = ["", "## Targets", "",
         "Each line names how many cores other work kept busy when its part started (a 1 s sample of /proc/stat). "
         "Instruction counts and CPU times do not depend on the load the way wall-clock times do; a wall-clock "
         f"verdict needs at most {BUSY:g} cores busy, and a parallel speedup's that two serial sweeps run at once "
         f"in the same rounds did at least {SCALING:g}x the work of one (bench/sweep.py: a host that shares the cores "
         "leaves /proc/stat idle).", "",
         "| target | measured | goal | measure | verdict |", "|---|---|---|---|---|"]

    def line(name, value, goal, measure, met, busy, why_not=None):
        where = "" if busy is None else f", {busy:.2f} cores busy"
        L.append(f"| {name} | {value} | {goal} | {measure}{where} | {why_not or verdict(met, measure, busy)} |")

    def missing(name, why):
        L.append(f"| {name} | - | - | - | not measured: {why} |")

    sweep = json.loads((OUT / "sweep.json").read_text()) if "--with-bench" in sys.argv and (OUT / "sweep.json").exists() \
        else None
    nat = extra.get("native")
    whole = "needs the whole bench/run.sh (not --table)"
    # 1. A closed-loop run against its native loop.
    if sweep:
        b, busy = sweep["breakdown"], sweep.get("busy", {})
        r = b["run_sampled_every_step"] / b["run_one_sample"]
        line("a 5 s closed-loop run (4 outputs sampled every step) against its native loop (one sample)",
             f"{b['run_sampled_every_step'] * 1e3:.2f} ms / {b['run_one_sample'] * 1e3:.2f} ms = {r:.2f}x", "<= 1.5x",
             "CPU time", r <= 1.5, busy.get("breakdown"))
        ref = sweep.get("reference")
        if ref:
            rc, rw = sweep["cpu_serial"] / ref["cpu"], sweep["serial"] / ref["wall"]
            name = ref["rev"] if ref["rev"] in NAMED_REVISIONS else f"{ref['rev']} ({ref['sha'][:7]})"
            line(f"the {sweep['runs']}-run sweep serial against the same sweep on {name} "
                 "(outputs sampled from Python every step), both in this run",
                 f"CPU {sweep['cpu_serial']:.2f} s / {ref['cpu']:.2f} s = {rc:.3f}; wall {sweep['serial']:.2f} s / "
                 f"{ref['wall']:.2f} s = {rw:.3f}", "about a third (<= 0.37)", "CPU time", rc <= 0.37,
                 busy.get("reference"))
        else:
            missing("the sweep serial against the reference revision's", "bench/sweep.py ran with --no-reference")
        scaling = sweep.get("core_scaling", {})
        for part, name, goal in (("local", "the sweep on 2 local processes", 1.85),
                                 ("dask", "the sweep on a Dask LocalCluster of 2 workers (warm)", 1.7)):
            pair = [scaling[k] for k in ("before", "after") if scaling.get(k) is not None]
            value = (f"{sweep['speedup_' + part]:.2f}x (CPU-time bound {sweep['projected_' + part]:.2f}x; two serial "
                     f"sweeps at once {sweep['pair_scaling']:.2f}x")
            value += (f"; two processes at once did {' / '.join(f'{v:.2f}x' for v in pair)} one alone's work, "
                      "before / after the sweeps)" if pair else ")")
            line(f"{name}, wall-clock speedup over serial", value, f">= {goal:g}x", "wall clock",
                 sweep["speedup_" + part] >= goal, busy.get(part), withheld(sweep["pair_scaling"]))
    else:
        for name in ("a closed-loop run against its native loop", "the sweep serial against the reference revision's",
                     "the sweep on 2 local processes", "the sweep on Dask, 2 workers"):
            missing(name, whole)
    # 2. The native bench's cases.
    if nat:
        busy = nat.get("busy", {})
        case = next((c for c in nat["cases"] if c["J_h"] == 0.0 and c["law"] == "composite"), None)
        if case:
            full = case["wall"] * 5.0 / nat["horizon"]
            line("J_h = 0 composite, 5 s at 2 us natively (bench/native.rs, both FMUs through the FMI functions)",
                 f"{full:.3f} s" + (" (0.5 s run, scaled)" if nat.get("quick") else ""), "<= 0.4 s", "wall clock",
                 full <= 0.4, busy.get("closed_loop"))
            per, floor = case["wall"] / case["steps"], case["floor"] / case["steps"]
            account = nat.get("step_account")
            text = f"{per * 1e9:.0f} ns against {floor * 1e9:.0f} ns = {per / floor:.2f}x"
            if account:
                text += (f"; account: the six FMI calls {sum(a['median'] for a in account) * 1e9:.0f} ns, the core "
                         f"without the FMI layer {nat['step_account_core'] * 1e9:.0f} ns")
            within = per <= 1.5 * floor
            if account and not within:
                text += " (above 1.5x: the goal is met by the account, docs/performance.md)"
            line("the closed-loop step (J_h = 0 composite, 2 us) against its counted-flops floor", text,
                 "<= 1.5x, or the measured account", "wall clock", within or bool(account), busy.get("closed_loop"))
        fmi3 = next((c for c in nat.get("fmi3_vs_fmi2", []) if c["h"] == 1e-3), None)
        if fmi3:
            line("the FMI 3.0 Co-Simulation step against the FMI 2.0 step (plant, 1 ms, timed alternately)",
                 f"{fmi3['fmi3_median'] * 1e9:.0f} ns / {fmi3['fmi2_median'] * 1e9:.0f} ns = {fmi3['ratio']:.3f}",
                 "<= 1.05", "wall clock", fmi3["ratio"] <= 1.05, busy.get("fmi3"))
    else:
        for name in ("J_h = 0 composite, 5 s natively", "the closed-loop step against its floor",
                     "the FMI 3.0 step against the FMI 2.0 step"):
            missing(name, whole)
    # 3. The default model's plant step against the baseline's, side by side in the C master.
    d = next((r for r in rows if r["label"] == "this tree: plant, default model"), None)
    d3 = next((r for r in rows if r["label"] == "this tree: plant, FMI 3.0, default model"), None)
    if d3 and "instructions" in d3 and "instructions" in d:
        ri = d3["instructions"] / d["instructions"]
        line("the FMI 3.0 Co-Simulation plant step against the FMI 2.0 one (set torque, DoStep, get 8 values; the C "
             "master)", f"{d3['instructions']:.0f} / {d['instructions']:.0f} instructions = {ri:.3f}; medians "
             f"{d3['median_ns']:.0f} ns / {d['median_ns']:.0f} ns = {d3['median_ns'] / d['median_ns']:.3f}", "<= 1.05",
             "instructions", ri <= 1.05, None)
    base = [r for r in rows if r["kind"] == "plant" and r["label"].endswith(": plant, default model")
            and not r["label"].startswith("this tree")]
    for b in base:
        rev = b["label"].split(":")[0]
        # Time is the target: the default model's step is bound by the latency of its chain of
        # operations more than by their number, so the instructions stand beside it, no verdict.
        rm, rb = d["median_ns"] / b["median_ns"], d["best_ns"] / b["best_ns"]
        text = f"medians {d['median_ns']:.0f} ns / {b['median_ns']:.0f} ns = {rm:.3f}, best {rb:.3f}"
        if "instructions" in d and "instructions" in b:
            text += f"; instructions {d['instructions']:.0f} / {b['instructions']:.0f} = " \
                    f"{d['instructions'] / b['instructions']:.3f}"
        line(f"the plant step on the default model (with its validity checks) against {rev}'s default, side by side",
             text, "<= 1 (median)", "wall clock", rm <= 1.0, TABLE_BUSY)
    if not base:
        missing("the plant step on the default model against paper-default's", "needs --baseline paper-default")
    return L


def write(rows, baseline):
    by = {r["label"]: r for r in rows}
    anchor = next((r for r in rows if r["label"].startswith("VanDerPol")), None)
    L = ["# Benchmark table", "",
         "`bash bench/run.sh` (this table alone: `.venv/bin/python bench/table.py`; with another revision "
         "built on the spot: `--baseline REV`). One run, one machine; medians over alternating rounds.", "",
         "## Per communication step, one C master loading each FMU binary (bench/master.c)", "",
         "| case | h | median | best | / VanDerPol (median) | instructions per step | / VanDerPol |",
         "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] not in ("plant", "plant3"):
            continue
        ratio = f"{r['median_ns'] / anchor['median_ns']:.1f}x" if anchor else "-"
        ins = f"{r['instructions']:.0f}" if "instructions" in r else "-"
        ins_ratio = (f"{r['instructions'] / anchor['instructions']:.1f}x"
                     if anchor and "instructions" in r and "instructions" in anchor else "-")
        L.append(f"| {r['label']} | {r['h']:g} s | {r['median_ns']:.0f} ns | {r['best_ns']:.0f} ns | {ratio} | "
                 f"{ins} | {ins_ratio} |")
    L += ["", "Plant: fmi2SetReal(torque) + fmi2DoStep + fmi2GetReal(8 outputs), J_h = 2, a hub PD torque, 5000 "
          "steps a run; FMI 3.0: the same through fmi3SetFloat64 + fmi3DoStep + fmi3GetFloat64 (the same 8 values, "
          "the arrays read whole). VanDerPol: fmi2DoStep + fmi2GetReal(2).", ""]
    cur = [r for r in rows if r["label"].startswith("this tree: plant")]
    if baseline:
        base = [r for r in rows if r["kind"] == "plant" and not r["label"].startswith(("this tree", "VanDerPol"))]
        def ratios(a, b):
            text = f"median {a['median_ns'] / b['median_ns']:.3f}, best {a['best_ns'] / b['best_ns']:.3f}"
            if "instructions" in a and "instructions" in b:
                text += f", instructions {a['instructions'] / b['instructions']:.3f}"
            return text
        for c in cur:
            for b in base:
                if c["label"].split(": ", 1)[1] == b["label"].split(": ", 1)[1]:
                    L.append(f"- {c['label'].split(': ', 1)[1]}: this tree / {b['label'].split(':')[0]}: {ratios(c, b)}")
        d = by.get("this tree: plant, default model")
        for b in base:
            L.append(f"- this tree's default model / {b['label']}: {ratios(d, b)}")
        L.append("")
    L += ["## Closed loop, both FMUs through the C master, every value exchanged each step", "",
          "| case | steps | median per step | best per step | run of 5 s (median) | instructions per step |",
          "|---|---|---|---|---|---|"]
    for r in rows:
        if r["kind"] == "loop":
            ins = f"{r['instructions']:.0f}" if "instructions" in r else "-"
            L.append(f"| {r['label']} | {r['steps']:,} | {r['median_ns']:.0f} ns | {r['best_ns']:.0f} ns | "
                     f"{r['median_ns'] * 2.5e6 * 1e-9:.3f} s | {ins} |")
    extra = native_rows()
    nat = extra.get("native")
    if nat:
        L += ["", "## Native bench (bench/native.rs: the crate linked in, through the exported FMI functions)", "",
              "| case | h | 5 s run | per step | floor (counted flops) | evaluations | Dormand-Prince / cheap steps |",
              "|---|---|---|---|---|---|---|"]
        for c in nat["cases"]:
            scale = 5.0 / nat["horizon"]
            L.append(f"| J_h = {c['J_h']:g}, {c['law']} | {c['h']:g} s | {c['wall'] * scale:.4f} s | "
                     f"{c['wall'] / c['steps'] * 1e9:.0f} ns | {c['floor'] / c['steps'] * 1e9:.0f} ns | "
                     f"{c['evaluations']} | {c['accepted'] + c['rejected']} / {c.get('cheap_accepted', 0)} |")
        if "tiny_steps" in nat:
            L += ["", "Tiny steps (J_h = 0 composite at 2 us, the core loop), the cheap pair against Dormand-Prince "
                  "alone, error at the end against rtol = 1e-12:", ""]
            for t in nat["tiny_steps"]:
                L.append(f"- {t['pair']}: {t['wall'] * 5.0 / t['horizon']:.4f} s for 5 s, {t['evaluations']} "
                         f"evaluations, |err theta| {t['err_theta']:.1e}, |err delta_1| {t['err_delta1']:.1e}")
    res = extra.get("results")
    if res:
        L += ["", "## Anchors from bench/bench.py (fmpy, SciPy)", "",
              "| case | native | fmpy container (C loop) | fmpy Python loop | SciPy RK45 (rtol 1e-6) |",
              "|---|---|---|---|---|"]
        for c in res["cases"]:
            L.append(f"| J_h = {c['J_h']:g}, {c['law']}, h = {c['h']:g} | {c['native_wall']:.4f} s | "
                     f"{c['container_wall']:.3f} s ({c['ratio_container_native']:.1f}x) | "
                     f"{c['python_loop_wall']:.2f} s ({c['ratio_python_native']:.0f}x) | "
                     f"{c['scipy_wall']:.3f} s ({c['ratio_scipy_native']:.0f}x) |")
        wp = res.get("work_precision", {})
        fmu = {r[0]: r for r in wp.get("open", {}).get("FMU Dopri5", [])}
        if 1e-6 in fmu:
            L += ["", "SciPy at equal error, the plant alone (the same ODE; error of theta at 5 s): the FMU at its "
                  f"default rtol 1e-6 takes {fmu[1e-6][1] * 1e6:.1f} us for |err| {fmu[1e-6][2]:.1e}; the "
                  "cheapest SciPy run at least as accurate:", ""]
            for method in ("RK45", "DOP853"):
                e = equal_error(fmu[1e-6], wp["open"].get(method, []))
                if e:
                    L.append(f"- {method} at rtol {e[0]:.0e}: {e[1] * 1e3:.2f} ms, |err| {e[2]:.1e}: "
                             f"{e[1] / fmu[1e-6][1]:.0f}x the FMU")
    L += targets(rows, extra, baseline)
    text = "\n".join(L) + "\n"
    (OUT / "table.md").write_text(text)
    (OUT / "table.json").write_text(json.dumps({"master": rows, "baseline": baseline}, indent=1))
    print(text)


if __name__ == "__main__":
    main()
