#!/usr/bin/env bash
# Builds the release preset, runs every Google Benchmark executable (build/release/bin/*_bench,
# one per bench/*_bench.cc of a module, see pliant_add_module_benchmarks in
# cmake/PliantHelpers.cmake) and writes docs/benchmarks.md: the machine, the date, the commit,
# and each figure beside its target and the peer's figure.
#
#   bash scripts/bench.sh              full run (PLIANT_BENCH_FULL=1: the calibration's full
#                                      cases), writes docs/benchmarks.md
#   bash scripts/bench.sh --quick      smoke check: --benchmark_min_time=0.01, the reduced
#                                      calibration cases; writes build/release/bench/benchmarks.md
#   bash scripts/bench.sh --only NAME  run only the executables whose name contains NAME
#                                      (repeatable); the page lists what was run
#   bash scripts/bench.sh --out FILE   write the page to FILE instead
#   bash scripts/bench.sh --no-build   use the existing build/release
#   bash scripts/bench.sh --report-only  rewrite the page from the JSON of the last run
#
# Every run sets OPENBLAS_NUM_THREADS=1: OpenBLAS's own threads spin against the benchmark's on
# a small machine and make CHOLMOD's timings erratic (the modules that run in parallel set it
# themselves too). The JSON of each executable goes to build/release/bench/<name>.json through
# --benchmark_out (the benchmarks also print to stdout, which would break a JSON read from it);
# their console output goes to build/release/bench/<name>.log.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

quick=0
build=1
report_only=0
out=""
only=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=1 ;;
    --no-build) build=0 ;;
    --report-only) report_only=1; build=0 ;;
    --out) out="$2"; shift ;;
    --only) only+=("$2"); shift ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "bench.sh: error: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
if [[ -z "$out" ]]; then
  if [[ $quick == 1 ]]; then out="build/release/bench/benchmarks.md"; else out="docs/benchmarks.md"; fi
fi

if [[ $build == 1 ]]; then
  cmake --preset release
  cmake --build --preset release -j "$(nproc)"
fi

bin="build/release/bin"
results="build/release/bench"

export OPENBLAS_NUM_THREADS=1
if [[ $quick == 1 ]]; then
  unset PLIANT_BENCH_FULL
  extra=(--benchmark_min_time=0.01)
else
  export PLIANT_BENCH_FULL=1
  extra=()
fi

if [[ $report_only == 0 ]]; then
rm -rf "$results"
mkdir -p "$results"
start=$(date +%s)
ran=()
for exe in "$bin"/*_bench; do
  [[ -x "$exe" ]] || continue
  name=$(basename "$exe")
  if [[ ${#only[@]} -gt 0 ]]; then
    keep=0
    for o in "${only[@]}"; do [[ "$name" == *"$o"* ]] && keep=1; done
    [[ $keep == 1 ]] || continue
  fi
  echo "bench.sh: running $name" >&2
  t0=$(date +%s)
  "$exe" "${extra[@]}" --benchmark_out="$results/$name.json" --benchmark_out_format=json \
    >"$results/$name.log" 2>&1 || { echo "bench.sh: error: $name failed, see $results/$name.log" >&2; exit 1; }
  echo "bench.sh: $name took $(( $(date +%s) - t0 )) s" >&2
  ran+=("$name")
done
if [[ ${#ran[@]} -eq 0 ]]; then
  echo "bench.sh: error: no benchmark executable in $bin" >&2
  exit 1
fi
echo $(( $(date +%s) - start )) >"$results/seconds"
echo "$quick" >"$results/quick"
fi
seconds=$(cat "$results/seconds")
quick=$(cat "$results/quick")

commit=$(git rev-parse --short=12 HEAD)
if [[ -n "$(git status --porcelain --untracked-files=no)" ]]; then commit="$commit (dirty)"; fi
[[ -f "$results/commit" ]] && commit=$(cat "$results/commit") || echo "$commit" >"$results/commit"
cpu=$(grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')
cores=$(nproc)
mem_kb=$(grep -m1 MemTotal /proc/meminfo | awk '{print $2}')
compiler=$(c++ --version | head -1)
flags=$(grep -m1 '^CMAKE_CXX_FLAGS:' build/release/CMakeCache.txt | cut -d= -f2- || true)
os=$( (. /etc/os-release && echo "$PRETTY_NAME") 2>/dev/null || uname -sr)

mkdir -p "$(dirname "$out")"
python3 - "$results" "$out" "$quick" "$seconds" "$commit" "$cpu" "$cores" "$mem_kb" \
  "$compiler" "$flags" "$os" <<'PY'
import datetime, glob, json, math, os, re, sys

results, out, quick, seconds, commit, cpu, cores, mem_kb, compiler, flags, os_name = sys.argv[1:]
quick = quick == "1"

# The peer's figures, copied from SOFA (reference/sofa README): SOFA v26.06.00, Release -O3, one
# thread, on a 2-core machine of the same kind as the project's.
SOFA = {
    "cantilever_large": "108 steps/s (TetrahedronFEMForceField large), "
                        "389 (FastTetrahedralCorotationalForceField)",
    "cylinder": "99.5 ms/step (SparseLDL, TetrahedronFEMForceField large), "
                "89.9 (FastTetrahedralCorotationalForceField)",
}
SOFA_SOURCE = "SOFA (reference/sofa README)"

runs = {}   # executable -> list of benchmark entries
context = {}
for path in sorted(glob.glob(os.path.join(results, "*.json"))):
    exe = os.path.basename(path)[:-5]
    with open(path) as f:
        data = json.load(f)
    context.setdefault("load_avg", data.get("context", {}).get("load_avg"))
    context.setdefault("date", data.get("context", {}).get("date"))
    runs[exe] = [b for b in data.get("benchmarks", []) if b.get("run_type", "iteration") == "iteration"]

def short(name):
    return re.sub(r"/(iterations:\d+|real_time|min_time:[0-9.]+s?)", "", name)

def find(exe, pattern):
    rx = re.compile(pattern)
    return [b for b in runs.get(exe, []) if rx.fullmatch(short(b["name"]))]

UNIT_SCALE = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}

def value(b, metric, unit):
    """The benchmark's figure in `unit`: a counter, or the real time per iteration."""
    if metric == "time":
        return b["real_time"] * UNIT_SCALE[b.get("time_unit", "ns")] / UNIT_SCALE[unit]
    v = b.get(metric)
    return None if v is None else float(v)

def fmt(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    a = abs(v)
    if a == 0:
        return "0"
    if a >= 1000:
        return f"{v:,.0f}"
    if a >= 100:
        return f"{v:.0f}"
    if a >= 10:
        return f"{v:.1f}"
    if a >= 0.01:
        return f"{v:.3g}"
    return f"{v:.2e}"

# Each figure: (what, executable, benchmark name pattern, metric, unit shown, scale applied to
# the value, how several matches combine, target (op, bound) or None, target text, peer text).
# Targets are those the modules were built against (docs/<module>.md says where each applies).
FIGURES = [
    ("FEM: SOFA's cantilever.scn (7350 tetrahedra, implicit Euler, CG 25 iterations, 1000 steps), one thread",
     "fem_cantilever_bench", r"BM_SofaCantilever/large_1thread", "steps_per_s", "steps/s", 1, "max",
     (">=", 600), ">= 600 steps/s", SOFA["cantilever_large"]),
    ("FEM: the same cantilever, one thread per core",
     "fem_cantilever_bench", r"BM_SofaCantilever/large", "steps_per_s", "steps/s", 1, "max",
     None, "more than one thread", SOFA["cantilever_large"]),
    ("FEM: SOFA's cylinder.scn (9984 tetrahedra, implicit Euler), CHOLMOD factor as CG preconditioner",
     "fem_cylinder_bench", r"BM_SofaCylinder/factor_pcg", "ms_per_step", "ms/step", 1, "max",
     ("<=", 10), "< 10 ms/step", SOFA["cylinder"]),
    ("FEM: the same cylinder, CHOLMOD refactorised every step (SOFA's way)",
     "fem_cylinder_bench", r"BM_SofaCylinder/cholmod_every_step", "ms_per_step", "ms/step", 1, "max",
     None, "-", SOFA["cylinder"]),
    ("FEM: quasi-static Newton on the cylinder (polar, exact tangent), average per iteration incl. analysis and first factorisation",
     "fem_cylinder_bench", r"BM_CylinderNewton/factor_pcg", "ms_per_newton_iter", "ms/iteration", 1, "max",
     ("<=", 10), "< 10 ms/iteration", "-"),
    ("Inverse: compliance W update (W_aa, W_ea from the factor), 10,368 tetrahedra",
     "inverse_inverse_bench", r"BM_ComplianceSolves/13", "time", "ms", 1, "max",
     ("<=", 10), "< 10 ms", "-"),
    ("Inverse: whole linearisation (assembly, factorisation, free motion, W), 10,368 tetrahedra",
     "inverse_inverse_bench", r"BM_ComplianceUpdate/13", "time", "ms", 1, "max",
     None, "-", "-"),
    ("Inverse: the paper scene, threaded, QP loop free-running: FEM loop rate",
     "inverse_inverse_bench", r"BM_ThreadedQpLoopRate", "fem_hz", "Hz", 1, "max",
     (">=", 50), ">= 50 Hz (the paper's FEM loop)", "-"),
    ("Inverse: the same run: QP loop rate",
     "inverse_inverse_bench", r"BM_ThreadedQpLoopRate", "qp_hz", "Hz", 1, "max",
     (">=", 600), ">= 600 Hz (the paper's QP loop)", "-"),
    ("QP: dense active-set solve, 3-5 actuators, 3-5 effector rows, cold, median (worst configuration)",
     "inverse_qp_bench", r"BM_Qp/n:\d/effectors:\d/warm:0", "us_p50", "us", 1, "max",
     ("<=", 20), "< 20 us", "-"),
    ("QP: the same, warm-started as in the control loop, median (worst configuration)",
     "inverse_qp_bench", r"BM_Qp/n:\d/effectors:\d/warm:1", "us_p50", "us", 1, "max",
     ("<=", 20), "< 20 us", "-"),
    ("Hand: forward kinematics + J_h + J_hm, five fingertips",
     "hand_kinematics_bench", r"BM_ForwardKinematicsAndJacobians", "time", "us", 1, "max",
     ("<=", 5), "< 5 us", "-"),
    ("Hand: one CLIK iteration (worst of transpose 3 and 5 fingers, DLS 5 fingers)",
     "hand_kinematics_bench", r"BM_ClikIteration.*", "time", "us", 1, "max",
     ("<=", 10), "< 10 us", "-"),
    ("Contact: detection between the S5FH's 23 link meshes and a deforming object of 2,978 boundary triangles, per FEM tick (1 mm margin, 2 mm largest penetration)",
     "contact_collision_bench", r"BM_HandAgainstDeformingObject/2", "time", "ms", 1, "max",
     ("<=", 2), "< 2 ms", "-"),
    ("Contact: one round (Newton, detection, W for the touching rows, the LCP) of a quasi-static Lagrangian contact step on the paper's cylinder (2,592 tetrahedra), worst of a side pad (5 rows) and a plate on the top (49 rows)",
     "contact_lagrangian_bench", r"BM_LagrangianContactStep.*", "ms_per_round", "ms", 1, "max",
     ("<=", 5), "< 5 ms", "-"),
    ("Contact: one implicit-Euler Lagrangian step (factorisation, free motion, detection, W for 49 rows, the LCP) on the same cylinder",
     "contact_lagrangian_bench", r"BM_ContactEulerStep.*", "time", "ms", 1, "max",
     ("<=", 5), "< 5 ms", "-"),
    ("Inverse with contacts: the QP of a fingertip and 25 table rows (contact-set iteration from two first guesses), per solve, median",
     "contact_inverse_contact_bench", r"BM_InverseWithTable.*", "qp_us_p50", "us", 1, "max",
     ("<=", 1667), "< 1667 us (600 Hz, the paper's QP loop)", "-"),
    ("Inverse with contacts: the FEM update of the same scene (free motion, detection, W for the fingertip and the table rows), median",
     "contact_inverse_contact_bench", r"BM_InverseWithTable.*", "fem_ms_p50", "ms", 1, "max",
     ("<=", 20), "< 20 ms (50 Hz, the paper's FEM loop)", "-"),
    ("Calibration: default calibration of the CalculiX control cylinder (799 nodes, 5 frames; linear fit, then quadratic by the linearised search)",
     "calibration_calibration_bench", r"ControlCylinder/2", "seconds", "s", 1, "max",
     ("<=", 20), "< 20 s", "-"),
    ("Calibration: the control cylinder by default, dE/E",
     "calibration_calibration_bench", r"ControlCylinder/2", "dE_rel", "%", 100, "absmax",
     ("abs<=", 3), "|dE|/E <= 3 %", "-"),
    ("Calibration: the control cylinder by default, dnu",
     "calibration_calibration_bench", r"ControlCylinder/2", "dnu", "", 1, "absmax",
     ("abs<=", 0.05), "|dnu| <= 0.05", "-"),
    ("Calibration: the control cylinder, quadratic by Nelder-Mead over the real error: time",
     "calibration_calibration_bench", r"ControlCylinder/1", "seconds", "s", 1, "max",
     None, "-", "-"),
    ("Calibration: the control cylinder, quadratic by Nelder-Mead: dE/E",
     "calibration_calibration_bench", r"ControlCylinder/1", "dE_rel", "%", 100, "absmax",
     None, "-", "-"),
    ("Calibration: the control cylinder, quadratic by Nelder-Mead: dnu",
     "calibration_calibration_bench", r"ControlCylinder/1", "dnu", "", 1, "absmax",
     None, "-", "-"),
    ("Calibration: the control cylinder, linear tetrahedra only: time",
     "calibration_calibration_bench", r"ControlCylinder/0", "seconds", "s", 1, "max",
     None, "-", "-"),
    ("Calibration: the control cylinder, linear tetrahedra only: dE/E",
     "calibration_calibration_bench", r"ControlCylinder/0", "dE_rel", "%", 100, "absmax",
     None, "-", "-"),
    ("Calibration: the control cylinder, linear tetrahedra only: dnu",
     "calibration_calibration_bench", r"ControlCylinder/0", "dnu", "", 1, "absmax",
     None, "-", "-"),
    ("Calibration: linear tetrahedra, ~5,000 of them, 4 loaded frames of ~50,000 points, 3 starts",
     "calibration_calibration_bench", r"Timing", "seconds", "s", 1, "max",
     None, "-", "-"),
    ("Calibration: synthetic recordings (quadratic truth), default calibration, mean |dE|/E over the seeds",
     "calibration_calibration_bench", r"SyntheticAccuracy", "mean_dE_rel", "%", 100, "max",
     ("<=", 2), "<= 2 %", "-"),
    ("Calibration: synthetic recordings, mean |dnu| over the seeds",
     "calibration_calibration_bench", r"SyntheticAccuracy", "mean_dnu", "", 1, "max",
     ("<=", 0.03), "<= 0.03", "-"),
    ("Calibration: synthetic recordings, true E inside the 95 % interval",
     "calibration_calibration_bench", r"SyntheticAccuracy", "coverage_E", "%", 100, "max",
     (">=", 90), ">= 90 %", "-"),
    ("Calibration: synthetic recordings, true nu inside the 95 % interval",
     "calibration_calibration_bench", r"SyntheticAccuracy", "coverage_nu", "%", 100, "max",
     (">=", 90), ">= 90 %", "-"),
    ("Calibration: CalculiX controls (20, C3D10 NLGEOM truth on a finer mesh), corotated template, max |dE|/E",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "max_dE_rel", "%", 100, "max",
     ("<=", 3), "<= 3 % on every control", "-"),
    ("Calibration: CalculiX controls, max |dnu| where nu is identifiable",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "max_dnu", "", 1, "max",
     ("<=", 0.05), "<= 0.05", "-"),
    ("Calibration: CalculiX controls, true E inside the reported 95 % interval",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "coverage_E", "%", 100, "max",
     (">=", 90), ">= 90 %", "-"),
    ("Calibration: CalculiX controls, true nu inside the reported 95 % interval",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "coverage_nu", "%", 100, "max",
     (">=", 90), ">= 90 %", "-"),
    ("Calibration: CalculiX controls, median 95 % half-width of E / rms error of E",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "halfwidth_over_rms_E", "", 1, "max",
     ("<=", 2), "<= 2", "-"),
    ("Calibration: CalculiX controls, median 95 % half-width of nu / rms error of nu",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "halfwidth_over_rms_nu", "", 1, "max",
     ("<=", 2), "<= 2", "-"),
    ("Calibration: CalculiX controls, nu called unidentifiable",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "unidentifiable_nu", "%", 100, "max",
     ("<=", 25), "<= 25 %", "-"),
    ("Calibration: CalculiX controls, median time of one `pliant calibrate` (whole command)",
     "calibration_ccx_controls_bench", r"CalculixControls/corotated", "median_seconds", "s", 1, "max",
     None, "-", "-"),
    ("Calibration: CalculiX controls, St Venant-Kirchhoff template, max |dE|/E",
     "calibration_ccx_controls_bench", r"CalculixControls/stvenant_kirchhoff", "max_dE_rel", "%", 100,
     "max", ("<=", 3), "<= 3 % on every control", "-"),
    ("Calibration: CalculiX controls, St Venant-Kirchhoff template, rms |dE|/E",
     "calibration_ccx_controls_bench", r"CalculixControls/stvenant_kirchhoff", "rms_dE_rel", "%", 100,
     "max", None, "-", "-"),
    ("Calibration: CalculiX controls, St Venant-Kirchhoff template, true nu inside the 95 % interval",
     "calibration_ccx_controls_bench", r"CalculixControls/stvenant_kirchhoff", "coverage_nu", "%", 100,
     "max", (">=", 90), ">= 90 %", "-"),
    ("Calibration: CalculiX controls, St Venant-Kirchhoff template, max |dnu| where nu is identifiable",
     "calibration_ccx_controls_bench", r"CalculixControls/stvenant_kirchhoff", "max_dnu", "", 1,
     "max", ("<=", 0.05), "<= 0.05", "-"),
]

def cell(text):
    return text.replace("|", "\\|")

def combine(values, how):
    values = [v for v in values if v is not None]
    if not values:
        return None
    if how == "absmax":
        return max(values, key=abs)
    return max(values)

def verdict(v, target):
    if target is None or v is None:
        return ""
    op, bound = target
    if op == ">=":
        return "met" if v >= bound else "**not met**"
    if op == "<=":
        return "met" if v <= bound else "**not met**"
    if op == "abs<=":
        return "met" if abs(v) <= bound else "**not met**"
    return ""

lines = []
w = lines.append
w("# Benchmarks")
w("")
w("Written by `scripts/bench.sh`; do not edit by hand. Each module page says what its")
w("benchmarks measure; this page holds the figures, with the machine and the commit they were")
w("measured on. Reproduce with `bash scripts/bench.sh` (full) or `bash scripts/bench.sh --quick`")
w("(a smoke check with a small `--benchmark_min_time` and the reduced calibration cases).")
w("")
w("| | |")
w("|---|---|")
w(f"| measured | {context.get('date') or '-'} (start of the first benchmark) |")
w(f"| generated | {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} |")
w(f"| commit | `{commit}` |")
w(f"| mode | {'quick (smoke check: these figures are not measurements)' if quick else 'full (PLIANT_BENCH_FULL=1)'} |")
w(f"| CPU | {cpu}, {cores} cores |")
w(f"| memory | {int(mem_kb) / 1048576:.1f} GiB |")
w(f"| system | {os_name} |")
w(f"| compiler | {compiler}; release preset, flags `{flags.strip() or '(none)'}` |")
la = context.get("load_avg")
if la:
    w(f"| load average at the first benchmark's start | {', '.join(f'{x:.2f}' for x in la)} |")
w(f"| environment | `OPENBLAS_NUM_THREADS=1` |")
w(f"| time of the run | {int(seconds) // 60} min {int(seconds) % 60} s (benchmarks only) |")
w(f"| executables | {', '.join('`' + e + '`' for e in sorted(runs))} |")
w("")
w("Times are wall-clock times. On a shared machine they vary with the load: compare figures")
w("measured on the same page.")
w("")
w("## Figures against their targets")
w("")
w("| figure | value | target | | peer |")
w("|---|---|---|---|---|")
for what, exe, pattern, metric, unit, scale, how, target, target_text, peer in FIGURES:
    if exe not in runs:
        continue
    vals = [value(b, metric, unit if metric == "time" else "s") for b in find(exe, pattern)]
    v = combine(vals, how)
    v = None if v is None else v * scale
    shown = "-" if v is None else (fmt(v) + (" " + unit if unit else ""))
    peer_text = peer if peer == "-" else f"{peer} [{SOFA_SOURCE}]"
    w(f"| {cell(what)} (`{exe}`) | {shown} | {cell(target_text)} | {verdict(v, target)} | {cell(peer_text)} |")
w("")
w("## Every benchmark")
w("")
w("Time is the wall-clock time of one benchmark iteration; the counters are those the benchmark")
w("reports (names as in the source: `_ms` milliseconds, `_us` microseconds, `_hz` per second,")
w("`_rel` a fraction).")
for exe in sorted(runs):
    w("")
    w(f"### `{exe}`")
    w("")
    w("| benchmark | time | iterations | counters |")
    w("|---|---|---|---|")
    for b in runs[exe]:
        counters = []
        for k, v in b.items():
            if k in ("name", "run_name", "run_type", "repetitions", "repetition_index", "threads",
                     "iterations", "real_time", "cpu_time", "time_unit", "family_index",
                     "per_family_instance_index", "aggregate_name", "aggregate_unit", "label",
                     "error_occurred", "error_message"):
                continue
            if isinstance(v, (int, float)):
                counters.append(f"{k} {fmt(float(v))}")
        t = f"{fmt(b['real_time'])} {b.get('time_unit', 'ns')}"
        if b.get("error_occurred"):
            t = "error: " + b.get("error_message", "")
        # A counter named "iterations" (the QP's working-set changes) replaces the run's
        # iteration count in Google Benchmark's JSON: show it as a counter.
        its = b.get("iterations", "")
        if isinstance(its, float) and not its.is_integer():
            counters.insert(0, f"iterations (counter) {fmt(its)}")
            its = "-"
        w(f"| `{short(b['name'])}` | {t} | {its} | {', '.join(counters)} |")
w("")
with open(out, "w") as f:
    f.write("\n".join(lines))
print(f"bench.sh: wrote {out}")
PY
