"""How a solve shows in the reproduction's tables and text: forces and iteration counts of
successful solves only, a failed solve by its status class, numbers with fixed decimals.

A failed solve's iterations, forces and message change from run to run (with the BLAS threads)
and from release to release, so the tables give its status class only ("fails (inaccurate:
SLSQP stopped early)", "fails (solver_error)", "infeasible"); :mod:`limbsim.models.paper_arm.reproduce`
writes the tables these cells fill.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from limbsim.sharing import Status
from limbsim.solve.posture_solver import PostureSolution
from limbsim.models.paper_arm.table4_plot import Table4Curve

__all__ = ["NOT_CONVERGED", "table4_plot_notes"]

NOT_CONVERGED = "n/a"  # iterations of a solve that did not succeed: they vary run to run


def _fixed(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals; NaN as ``nan``; no minus sign on a rounded zero (a
    force of -1e-12 N must not print differently from +1e-12 N in another run)."""
    if math.isnan(value):
        return "nan"
    text = f"{value:.{decimals}f}"
    return text.lstrip("-") if float(text) == 0.0 else text


def _md_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    def cell(v: object) -> str:
        if isinstance(v, float):
            return "n/a" if math.isnan(v) else _fixed(v, 3)
        return str(v)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)



def _stopped_early(sol: PostureSolution) -> bool:
    """True for a solve that returned forces short of the optimum (SLSQP's early stop:
    INACCURATE with its forces kept), which the tables show for what they explain."""
    return sol.status is Status.INACCURATE and bool(np.all(np.isfinite(sol.forces_N)))


def _returned(sol: PostureSolution) -> bool:
    """True when the solver returned forces: an optimum or an early stop."""
    return sol.success or _stopped_early(sol)


def _returned_activation(sol: PostureSolution, k: int) -> float:
    """Eq. 13 activation of muscle ``k`` from the forces the solver returned (NaN if none)."""
    if sol.success:
        return float(sol.activations[k])
    if not _stopped_early(sol) or not sol.hill.active_force_N[k] > 0.0:
        return math.nan
    return float((sol.forces_N[k] - sol.hill.passive_force_N[k]) / sol.hill.active_force_N[k])


def _force(sol: PostureSolution, strings: Sequence[str]) -> float:
    """The summed force of ``strings`` in a successful solve; NaN otherwise (a failed run's
    forces depend on the release and the platform: the tables give its status class only)."""
    if not sol.success:
        return math.nan
    return sol.forces_by_group({"g": strings})["g"]


def _iterations(sol: PostureSolution) -> int | str:
    """The solver's iteration count of a successful solve, else :data:`NOT_CONVERGED`: a
    failed SLSQP run stops after a different number of iterations from run to run."""
    return sol.sharing.iterations if sol.success else NOT_CONVERGED


def _above_optimum_pct(sol: PostureSolution, optimum: PostureSolution) -> float:
    """How far, in % of the optimum's objective, ``sol``'s objective lies above it."""
    best = optimum.sharing.objective_value
    return 100.0 * (sol.sharing.objective_value - best) / best


def _failure_reason(status: str, solver: str = "SLSQP") -> str:
    """``"inaccurate: SLSQP stopped early"``, ``"solver_error"``: a failed solve's status
    class, the only detail of it the tables and text give."""
    if status == Status.INACCURATE.name:
        return f"inaccurate: {solver} stopped early"
    return status.lower()


def _failure_class(status: str, solver: str = "SLSQP") -> str:
    """``"fails (inaccurate: SLSQP stopped early)"``, ``"fails (solver_error)"``."""
    return f"fails ({_failure_reason(status, solver)})"


def _status_note(sol: PostureSolution) -> str:
    """The status for a table cell: "optimal"; "infeasible" with the largest load that can be
    held (an LP's answer, a property of the posture, not of the failed run); else the failure's
    class (:func:`_failure_class`)."""
    if sol.success:
        return "optimal"
    if sol.status is Status.INFEASIBLE:
        if sol.max_load_N is not None:
            return f"infeasible; holds at most {sol.max_load_N:.1f} N"
        return "infeasible; not even its own weight"
    return _failure_class(sol.status.name, _solver_name(sol))


def _solver_name(sol: PostureSolution) -> str:
    return {"CLARABEL": "Clarabel"}.get(sol.sharing.solver, sol.sharing.solver)


def _solved(curve: Table4Curve) -> np.ndarray:
    """The curve's normalised activations where its solve succeeded, NaN elsewhere (the table
    gives a failed run's status class only; the plot shows what SLSQP returned)."""
    ok = np.array([st == Status.OPTIMAL.name for st in curve.statuses])
    return np.where(ok, curve.normalized, math.nan)


def _curve_status(curve: Table4Curve, *, fails: bool = True) -> str:
    """A Table 4 cell: the curve's status classes by load (see :func:`_status_note`), each
    failure as ``fails (reason)`` (``fails=False``: the reason alone)."""
    names = sorted(set(curve.statuses), key=curve.statuses.index)
    if names == [Status.OPTIMAL.name]:
        return "optimal"
    solver = "SLSQP" if "SLSQP" in curve.label else "Clarabel"
    parts = []
    for name in names:
        loads = [f"{kg:.1f}" for kg, st in zip(curve.loads_kg, curve.statuses) if st == name]
        text = ("optimal" if name == Status.OPTIMAL.name else
                _failure_class(name, solver) if fails else _failure_reason(name, solver))
        parts.append(f"{text} at {_and_list(loads)} kg")
    return "; ".join(parts)


def _and_list(items: Sequence[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _no_forces(curve: Table4Curve) -> list[int]:
    """Indices of the loads the curve's solver returned no forces for (its line's gaps)."""
    return [i for i, v in enumerate(curve.activations) if math.isnan(v)]


def _early_range(curve: Table4Curve) -> str | None:
    """``"10.2-19.8 %"``: how far above the optimum the curve's early stops ended, or None."""
    if curve.above_optimum_pct is None:
        return None
    early = [float(p) for p, st in zip(curve.above_optimum_pct, curve.statuses)
             if st == Status.INACCURATE.name and math.isfinite(p)]
    if not early:
        return None
    lo, hi = min(early), max(early)
    return f"{lo:.1f} %" if f"{lo:.1f}" == f"{hi:.1f}" else f"{lo:.1f}-{hi:.1f} %"


def table4_plot_notes(curves: Sequence[Table4Curve]) -> list[str]:
    """The notes in the caption under the Table 4 plot: for each curve with loads its solver
    returned no forces for, which loads and why its line has a gap there (or, when that
    includes the 5.0 kg load it is normalised by, why it has no line); for SLSQP's early stops,
    that its points are not optima (INACCURATE) and how far above the optimum they ended."""
    notes = []
    for c in curves:
        failed = _no_forces(c)
        early = _early_range(c)
        if not failed and early is None:
            continue
        parts = []
        if failed:
            loads = _and_list([f"{c.loads_kg[i]:.1f}" for i in failed])
            statuses = _and_list(sorted({c.statuses[i].lower() for i in failed}))
            if failed[-1] == len(c.loads_kg) - 1:
                parts.append(f"no solution at {loads} kg ({statuses}); the "
                             f"{c.loads_kg[-1]:.1f} kg point it is normalised by is among them, "
                             f"so it has no normalised values and no line (not in the legend), "
                             f"not even a gap")
            else:
                parts.append(f"no solution at {loads} kg ({statuses}), hence the gap in its "
                             f"line (thin vertical lines)")
        if early is not None:
            parts.append(f"where it returned forces, SLSQP stopped early (absolute ftol on F in "
                         f"N): inaccurate, {early} above the converged F03")
        notes.append(f"limbsim {c.label}: " + "; ".join(parts) + "; see comparison.md.")
    return notes
