"""The paper's arm: limbsim against the leanest straightforward SciPy SLSQP loop, in one run.

Usage::

    python benchmarks/lean_baseline.py            # 300 postures, writes benchmarks/results_lean.md
    python benchmarks/lean_baseline.py --quick    # 60 postures (batch 1000), results_lean_quick.md

Issue #21 asks limbsim's one-posture ``solve`` to be at least 10x, and its batch at least 40x,
faster than a *lean* SLSQP loop: what someone would write without limbsim, from the MJCF alone.
The lean loop here uses none of limbsim's code in the timed part:

* **statics, straight from** ``mjcf/upper_limb.xml`` (``mujoco.MjModel.from_xml_path``): the
  three angles into ``qpos``, the joint-equality followers (the wrist's two halves, FPL's moving
  point) from their ``polycoef``; ``mj_fwdPosition`` (kinematics, tendon lengths and Jacobians)
  and ``mj_rne`` at ``qvel = 0`` (gravity); the load's generalised force from ``mj_jacSite`` at
  ``hand_end``; the chain rule to the three angles through the followers' slopes; dense moment
  arms ``-ten_J`` by ``mju_sparse2dense``; the elbow and wrist rows (the paper's balanced joints);
* **the Hill curves** of the paper (Eqs 10-11: Gaussian force-length, ``C_sh = 0.4``; exponential
  parallel element, ``C_PE = 5``, ``PE_max = 0.6``; rigid tendon), from the MJCF's ``force`` and
  tendon slack lengths (``<custom>``) and the optimal fibre lengths of the package's
  ``muscles.csv``, read once before the timing;
* **SciPy SLSQP on the formulation that converges**, fastest of those that do (as
  ``benchmarks/run.py`` chooses its fair baseline): for F02 ``Σ (F / PCSA)³`` (PCSA = Fmax /
  0.35 MPa) and F03 ``Σ (F / Fmax)²`` unknowns ``x = F / Fmax`` in ``[0, 1]`` (the paper's
  bounds), the objective divided by its value at ``x = 0.1`` (order one), ``ftol = 1e-12`` (in
  newtons SLSQP stops early on F03 and fails on F02, see :func:`limbsim.sharing.solve_slsqp`);
  for F01 ``Σ F²`` forces in N with ``ftol = 1e-6`` (the paper's formulation, which converges
  for ΣF²; on F/Fmax it needs ``ftol = 1e-12`` and takes ~4x as long); analytic gradients, the
  equilibrium ``A F = τ`` as an equality with its Jacobian, started from ``F = 0``; no checks
  of its answer;
* the activations ``(F - F_PE) / F_CE`` (Eq 13).

limbsim is ``PostureSolver(model, objective=..., backend="fast")`` (numba-compiled where
installed): ``solve(q, [PointLoad])`` per posture, and ``solve(Q, [PointLoadArray])`` of
10 000 postures of the same workload on one thread (issue #21's batch goal is >= 40x; the
table reads it against this lean loop too). Both sides solve the same postures and loads (``benchmarks/run.py``'s
workload: postures uniform in the joint ranges, 0-100 N down at the hand end), and the table
gives the largest force difference between them on the postures both solved (SLSQP fails where
the load cannot be held; limbsim reports those ``INFEASIBLE`` with the largest holdable load).

Rounds are interleaved (each round times every method and objective once) and each method's
best round is kept: on a machine shared with other work, the machine's load then falls on every
method alike instead of on whichever ran while it was busy. Times are this process's CPU time
(``time.process_time``; BLAS pinned to one thread): waiting for a core is not counted, but a
loaded machine still slows every method (shared caches), so read the ratios; the load average
is printed.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402
import scipy.optimize  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
MJCF = ROOT / "mjcf" / "upper_limb.xml"
MUSCLES_CSV = ROOT / "limbsim" / "models" / "paper_arm" / "data" / "muscles.csv"
OBJECTIVES = ("F01", "F02", "F03")
LABEL = {"F01": "F01 ΣF²", "F02": "F02 Σσ³", "F03": "F03 Σ(F/Fmax)²"}
INDEPENDENT = ("shoulder", "elbow", "wrist")
BALANCED = ("elbow", "wrist")
LOAD_SITE = "hand_end"
SPECIFIC_TENSION_PA = 35e4
C_SH, C_PE, PE_MAX = 0.4, 5.0, 0.6  # the paper's Hill parameters (Eqs 10-11)
SLSQP_FTOL = 1e-12  # F02, F03 on F / Fmax
F01_FTOL = 1e-6  # F01 in N (the paper's formulation, which converges for ΣF²)
SLSQP_MAXITER = 200
GOAL_SINGLE, GOAL_BATCH = 10.0, 40.0  # issue #21: x the lean loop


class LeanArm:
    """The paper arm read from its MJCF with MuJoCo alone, and one posture's SLSQP solve."""

    def __init__(self, path: Path = MJCF) -> None:
        m = self.m = mujoco.MjModel.from_xml_path(str(path))
        self.d = mujoco.MjData(m)
        name = lambda kind, i: mujoco.mj_id2name(m, kind, i)  # noqa: E731
        self.muscles = [name(mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
        tendons = m.actuator_trnid[:, 0]
        if list(tendons) != list(range(m.ntendon)):
            raise RuntimeError("the lean loop expects actuator i to pull tendon i")
        self.fmax = m.actuator_gainprm[:, 2].copy()  # a muscle's force [N]
        self.pcsa = self.fmax / SPECIFIC_TENSION_PA
        slack = {}
        for i in range(m.nnumeric):
            key = name(mujoco.mjtObj.mjOBJ_NUMERIC, i)
            if key.startswith("tendon_slack_length_"):
                slack[key.removeprefix("tendon_slack_length_")] = float(m.numeric_data[m.numeric_adr[i]])
        with MUSCLES_CSV.open(encoding="utf-8") as fh:
            rows = {r["name"]: r for r in csv.DictReader(line for line in fh if not line.startswith("#"))}
        self.slack = np.array([slack[n] for n in self.muscles])
        self.lopt = np.array([float(rows[n]["optimal_fibre_length_m"]) for n in self.muscles])
        jid = {name(mujoco.mjtObj.mjOBJ_JOINT, j): j for j in range(m.njnt)}
        self.leader_qpos = np.array([m.jnt_qposadr[jid[j]] for j in INDEPENDENT])
        self.leader_dof = np.array([m.jnt_dofadr[jid[j]] for j in INDEPENDENT])
        self.followers = []  # (qpos adr, dof adr, index of the leader among INDEPENDENT, polycoef)
        for e in range(m.neq):
            if m.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT:
                raise RuntimeError("the lean loop handles joint equalities only")
            follower, leader = int(m.eq_obj1id[e]), int(m.eq_obj2id[e])
            self.followers.append((int(m.jnt_qposadr[follower]), int(m.jnt_dofadr[follower]),
                                   INDEPENDENT.index(name(mujoco.mjtObj.mjOBJ_JOINT, leader)),
                                   m.eq_data[e, :5].copy()))
        self.rows = [INDEPENDENT.index(j) for j in BALANCED]
        self.site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, LOAD_SITE)
        self.dense = np.zeros((m.ntendon, m.nv))
        self.jacp = np.zeros((3, m.nv))
        self.chain = np.zeros((m.nv, len(INDEPENDENT)))  # d qpos / d q
        self.chain[self.leader_dof, np.arange(len(INDEPENDENT))] = 1.0
        self.bias = np.zeros(m.nv)

    def statics(self, q: np.ndarray, load_N: float):
        """(A, tau, MTU lengths) at angles q under load_N down at the hand end."""
        m, d = self.m, self.d
        d.qpos[self.leader_qpos] = q
        for qadr, dof, lead, c in self.followers:
            x = q[lead]
            d.qpos[qadr] = c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * c[4])))
            self.chain[dof, lead] = c[1] + x * (2 * c[2] + x * (3 * c[3] + x * 4 * c[4]))
        mujoco.mj_fwdPosition(m, d)
        mujoco.mj_rne(m, d, 0, self.bias)  # qvel = 0: gravity
        mujoco.mj_jacSite(m, d, self.jacp, None, self.site)
        mujoco.mju_sparse2dense(self.dense, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        held = self.bias - self.jacp[2] * -load_N  # torque the muscles supply: gravity - load's
        A = -(self.dense @ self.chain).T[self.rows]
        tau = (self.chain.T @ held)[self.rows]
        return A, tau, d.ten_length.copy()

    def hill(self, length: np.ndarray):
        strain = (length - self.slack) / self.lopt - 1.0
        active = self.fmax * np.exp(-(strain / C_SH) ** 2)
        passive = self.fmax / math.expm1(C_PE) * np.expm1(C_PE / PE_MAX * np.maximum(strain, 0.0))
        return active, passive

    def objective(self, name: str):
        """(unit, f, grad, ftol) of SLSQP's formulation: unknowns z = F / unit, objective of z.

        F02 and F03 work on x = F / Fmax, divided by the value at x = 0.1 (order one), ftol 1e-12;
        F01 on forces in N (ΣF² in N², ftol 1e-6): the formulation that converges fastest for
        ΣF² (its Hessian is 2 I in N; on F/Fmax it is 2 Fmax², and SLSQP then needs ftol 1e-12
        and takes ~4x as long, see benchmarks/results.md)."""
        if name == "F01":
            return np.ones(len(self.fmax)), (lambda z: float(z @ z)), (lambda z: 2.0 * z), F01_FTOL
        if name == "F02":
            c = (self.fmax / self.pcsa) ** 3 / np.sum((0.1 * self.fmax / self.pcsa) ** 3)
            return self.fmax, (lambda x: float(c @ (x * x * x))), (lambda x: 3.0 * c * x * x), SLSQP_FTOL
        c = np.full(len(self.fmax), 1.0 / (len(self.fmax) * 0.01))
        return self.fmax, (lambda x: float(c @ (x * x))), (lambda x: 2.0 * c * x), SLSQP_FTOL

    def solve(self, q: np.ndarray, load_N: float, objective) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(forces [N], activations) of one posture, or (None, None) where SLSQP fails."""
        A, tau, length = self.statics(q, load_N)
        active, passive = self.hill(length)
        unit, f, grad, ftol = objective
        Az = A * unit
        res = scipy.optimize.minimize(
            f, np.zeros(len(unit)), jac=grad, method="SLSQP", bounds=list(zip(np.zeros(len(unit)), self.fmax / unit)),
            constraints=[{"type": "eq", "fun": lambda z: Az @ z - tau, "jac": lambda z: Az}],
            options={"ftol": ftol, "maxiter": SLSQP_MAXITER})
        if not res.success:
            return None, None
        forces = res.x * unit
        return forces, (forces - passive) / active


def _workload(n: int):
    sys.path.insert(0, str(HERE))
    from run import workload  # noqa: PLC0415  (the same postures and loads as run.py)

    import limbsim  # noqa: PLC0415

    model = limbsim.load_model()
    q, w = workload(model, n)
    return model, q, w


def run(n: int, rounds: int, batch_n: int) -> str:
    import limbsim  # noqa: PLC0415
    from limbsim.solve.fast_one import kernels  # noqa: PLC0415

    load_start = os.getloadavg()[0]
    model, q_all, w_all = _workload(max(n, batch_n))
    q, w = q_all[:n], w_all[:n]
    lean = LeanArm()
    objectives = {o: lean.objective(o) for o in OBJECTIVES}
    solvers = {o: limbsim.PostureSolver(model, objective=o, backend="fast") for o in OBJECTIVES}
    point = [[limbsim.PointLoad(LOAD_SITE, (0.0, 0.0, -float(wi)))] for wi in w]
    q_batch, batch_loads = q_all[:batch_n], [limbsim.PointLoadArray.downward(w_all[:batch_n], LOAD_SITE)]
    clock = time.process_time
    methods = ("lean", "single", "batch")
    best = {(o, k): math.inf for o in OBJECTIVES for k in methods}
    answers = {}
    for _ in range(rounds):  # interleaved: every method and objective once per round
        for o in OBJECTIVES:
            t = clock()
            lean_out = [lean.solve(q[i], w[i], objectives[o]) for i in range(n)]
            best[(o, "lean")] = min(best[(o, "lean")], clock() - t)
            s = solvers[o]
            t = clock()
            single = [s.solve(q[i], point[i]) for i in range(n)]
            best[(o, "single")] = min(best[(o, "single")], clock() - t)
            t = clock()
            batch = s.solve(q_batch, batch_loads)
            best[(o, "batch")] = min(best[(o, "batch")], clock() - t)
            answers[o] = (lean_out, single, batch)
    load_end = os.getloadavg()[0]
    rows, summary = [], []
    for o in OBJECTIVES:
        lean_out, single, batch = answers[o]
        us = {k: 1e6 * best[(o, k)] / (batch_n if k == "batch" else n) for k in methods}
        lean_ok = np.array([f is not None for f, _ in lean_out])
        ok = np.array([sol.success for sol in single])
        both = lean_ok & ok
        df = max((float(np.max(np.abs(lean_out[i][0] - single[i].forces_N))) for i in np.flatnonzero(both)),
                 default=math.nan)
        da = max((float(np.nanmax(np.abs(lean_out[i][1] - single[i].activations))) for i in np.flatnonzero(both)),
                 default=math.nan)
        batch_same = bool(np.array_equal(np.asarray(batch.success)[:n], ok))
        r1, rb = us["lean"] / us["single"], us["lean"] / us["batch"]
        rows.append([LABEL[o], f"{us['lean']:,.0f}", f"{us['single']:.1f}", f"{r1:.1f}x",
                     "met" if r1 >= GOAL_SINGLE else "not met", f"{us['batch']:.1f}", f"{rb:.0f}x",
                     "met" if rb >= GOAL_BATCH else "not met", f"{int(lean_ok.sum())}/{int(ok.sum())}",
                     f"{df:.1e}", f"{da:.1e}", "yes" if batch_same else "no"])
        summary.append(f"{o} {us['lean']:,.0f} / {us['single']:.1f} / {us['batch']:.1f} µs "
                       f"({r1:.1f}x, {rb:.0f}x)")
    compiled = kernels() is not None
    head = ["objective", "lean SLSQP loop [µs]", "limbsim solve() per posture [µs]", "× (one posture)",
            f"goal >= {GOAL_SINGLE:.0f}x", f"limbsim solve(N), N = {batch_n:,} [µs / posture]", "× (batch)",
            f"goal >= {GOAL_BATCH:.0f}x", "solved lean/limbsim", "max |ΔF| [N]", "max |Δa|",
            "batch's first rows solved = one by one"]
    lines = ["# The paper's arm: limbsim against a lean SciPy SLSQP loop", "",
             f"Written by `python benchmarks/lean_baseline.py{' --quick' if n < 300 else ''}` on "
             f"{platform.machine()} ({os.cpu_count()} cores shared with other work; load average "
             f"{load_start:.1f} at the start, {load_end:.1f} at the end), Python {platform.python_version()}, "
             f"MuJoCo {mujoco.__version__}, SciPy {scipy.__version__}, NumPy {np.__version__}, one BLAS thread, "
             f"limbsim's kernels {'compiled by numba' if compiled else 'in numpy (no numba)'}. {n} postures "
             f"uniform in the joint ranges, 0-100 N down at the hand end (`benchmarks/run.py`'s workload); "
             f"the batch solves {batch_n:,} postures of the same workload (its first {n} are the loops'); "
             f"CPU time per posture, the best of {rounds} interleaved rounds.", "",
             "The lean loop is MuJoCo straight from `mjcf/upper_limb.xml` (`mj_fwdPosition`, `mj_rne` at rest, "
             "`mj_jacSite`, the followers' chain rule), the paper's Hill curves, SciPy SLSQP (F02, F03 on x = F/Fmax, "
             f"objective scaled to order one, ftol {SLSQP_FTOL:.0e}; F01 in N, ftol {F01_FTOL:.0e}; from F = 0) and the "
             "activations, written "
             "without limbsim's code (see the module docstring). limbsim is `PostureSolver(backend=\"fast\")`: "
             "`solve(q, loads)` one posture at a time and `solve(Q, loads)` of the batch (one thread).", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    lines += ["", "*solved*: SLSQP's success / limbsim's OPTIMAL (the other postures' loads cannot be held: "
              "SLSQP fails there, limbsim reports them INFEASIBLE); *max |ΔF|*, *max |Δa|*: between the two "
              "on the postures both solved (the same problem solved).", "",
              "Lean / limbsim one posture / limbsim batch: " + "; ".join(summary) + ".", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="60 postures, 3 rounds")
    parser.add_argument("--postures", type=int, default=None)
    parser.add_argument("--rounds", type=int, default=None)
    parser.add_argument("--batch", type=int, default=None, help="postures of limbsim's batch (10000; --quick 1000)")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    n = args.postures or (60 if args.quick else 300)
    rounds = args.rounds or (3 if args.quick else 5)
    text = run(n, rounds, args.batch or (1000 if args.quick else 10000))
    out = args.out or HERE / ("results_lean_quick.md" if args.quick else "results_lean.md")
    out.write_text(text, encoding="utf-8")
    print(text)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
