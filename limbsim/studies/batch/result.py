"""The result of :func:`limbsim.studies.batch.study.solve_batch`: the long table and its views (N, rad)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from limbsim.sharing import Objective
from limbsim.studies.batch.layout import _OPTIMAL
from limbsim.studies.batch.sink import _case_columns, read_results


@dataclass(frozen=True, eq=False)
class BatchResult:
    """The outcome of :func:`solve_batch`.

    Attributes:
        table: the long table (:data:`TABLE_COLUMNS`), one row per (posture_id, load_N,
            objective, muscle), cases in case order, muscles in model order within a case; None
            when the batch ran with ``keep_in_memory=False`` (the methods then read ``path``).
        muscle_names: (K,) muscle strings, the order within each case.
        joint_names: ``(shoulder, elbow, wrist)``.
        n_cases: cases in the result (with ``out`` and resume: in the final file).
        n_failed: cases whose status is not ``OPTIMAL``.
        n_resumed: cases of this batch found finished in the existing file and not re-solved.
        n_retried: cases of the existing file solved again because they had failed for a
            reason a retry can change (INACCURATE, ITERATION_LIMIT, SOLVER_ERROR).
        path: the results file, or None.
        elapsed_s: wall-clock time of the call, s.
    """

    table: pd.DataFrame | None = field(repr=False)
    muscle_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    n_cases: int
    n_failed: int
    n_resumed: int = 0
    path: Path | None = None
    elapsed_s: float = 0.0
    n_retried: int = 0

    @property
    def success(self) -> bool:
        """True when every case was solved."""
        return self.n_failed == 0

    def long(self) -> pd.DataFrame:
        """The long table (``table``, or read from ``path`` when it was not kept in memory)."""
        if self.table is not None:
            return self.table
        if self.path is None:
            raise ValueError("This BatchResult holds neither a table nor a file path.")
        return read_results(self.path)

    def _blocks(self) -> tuple[pd.DataFrame, int]:
        """The long table and the number of cases, checking one row per muscle per case."""
        table = self.long()
        k = len(self.muscle_names)
        muscles = table["muscle"].to_numpy(dtype=object)
        if len(muscles) % k or not np.all(
                muscles.reshape(-1, k) == np.array(self.muscle_names, dtype=object)):
            raise ValueError(f"The table does not hold one row per muscle ({k}: "
                             f"{', '.join(self.muscle_names)}) per case in model order; it was "
                             f"changed after the batch.")
        return table, len(muscles) // k

    def cases(self) -> pd.DataFrame:
        """One row per case: the case columns (everything but muscle, force_N, activation)."""
        table, _ = self._blocks()
        k = len(self.muscle_names)
        return table.iloc[::k][_case_columns(table)].reset_index(drop=True)

    def wide(self) -> pd.DataFrame:
        """One row per case: the case columns, then ``force_N.<muscle>`` and
        ``activation.<muscle>`` for every muscle."""
        table, n = self._blocks()
        k = len(self.muscle_names)
        out = table.iloc[::k][_case_columns(table)].reset_index(drop=True)
        forces = table["force_N"].to_numpy().reshape(n, k)
        acts = table["activation"].to_numpy().reshape(n, k)
        extra = {f"force_N.{m}": forces[:, i] for i, m in enumerate(self.muscle_names)}
        extra.update({f"activation.{m}": acts[:, i] for i, m in enumerate(self.muscle_names)})
        return pd.concat([out, pd.DataFrame(extra)], axis=1)

    def failed(self) -> pd.DataFrame:
        """One row per case that was not solved (status not ``OPTIMAL``), case columns."""
        cases = self.cases()
        return cases[cases["status"] != _OPTIMAL].reset_index(drop=True)

    def _pivot(self, column: str, objective: Objective | str | None) -> pd.DataFrame:
        table, n = self._blocks()
        k = len(self.muscle_names)
        heads = table.iloc[::k]
        values = table[column].to_numpy().reshape(n, k)
        index_cols = ["posture_id", "load_N", "objective"]
        keep = np.ones(n, dtype=bool)
        if objective is not None:
            name = Objective.parse(objective).value
            present = heads["objective"].to_numpy(dtype=object)
            keep = present == name
            if not keep.any():
                raise ValueError(f"No case used objective {name!r}; the table has "
                                 f"{', '.join(sorted(set(present)))}.")
            index_cols = ["posture_id", "load_N"]
        index = pd.MultiIndex.from_frame(heads.loc[keep, index_cols].reset_index(drop=True))
        return pd.DataFrame(values[keep], index=index,
                            columns=pd.Index(self.muscle_names, name="muscle"))

    def forces(self, objective: Objective | str | None = None) -> pd.DataFrame:
        """Muscle forces, N: rows = cases, columns = muscles.

        Args:
            objective: keep the cases of this objective (any name accepted by
                :meth:`Objective.parse`, e.g. ``"F02"``); the index is then
                ``(posture_id, load_N)``. None: all cases, index ``(posture_id, load_N,
                objective)``.

        Raises:
            ValueError: no case used that objective (the ones present are listed).
        """
        return self._pivot("force_N", objective)

    def activations(self, objective: Objective | str | None = None) -> pd.DataFrame:
        """Muscle activations (Eq. 13), like :meth:`forces`."""
        return self._pivot("activation", objective)


# --------------------------------------------------------------------------- the batch
