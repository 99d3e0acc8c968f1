"""orrery: planetary automatic transmissions from Python.

The Rust crates compile a transmission declared in the ``.gear`` language
into equations of motion and simulate it; this package exposes them to
Python with pandas results:

* :class:`Model` -- a built-in model (``"nine-speed"``, ``"simpson"``) or a
  ``.gear`` file: its equation listing, ratio table, static torques and
  simulations (one :class:`pandas.DataFrame` per run);
* :class:`Sweep` -- a calibration sweep file: one row of parameters,
  shift-quality metrics and status per run, run on all cores or, through
  :mod:`orrery.dask`, on a Dask cluster.

Errors from the Rust side arrive as :class:`ValueError` (bad input: an
unknown name, an unreadable or invalid file, a parameter out of bounds) or
:class:`RuntimeError` (a run that failed), with the Rust message. Runs
release the GIL.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from . import _native

__all__ = [
    "Model",
    "Sweep",
    "built_in_models",
    "built_in_scenarios",
    "rows_to_frame",
    "read_store",
    "__version__",
]

__version__: str = _native.__version__

PathLike = Union[str, "os.PathLike[str]"]


def built_in_models() -> List[str]:
    """The names of the models compiled into the package (``nine-speed``, ``simpson``)."""
    return list(_native.built_in_models())


def built_in_scenarios() -> List[str]:
    """The names of the built-in scenarios, plus ``run-up`` (generated for any model)."""
    return list(_native.built_in_scenarios())


class Model:
    """A transmission model, compiled and checked.

    ``Model("nine-speed")`` is a built-in model (simulated as generated
    code); ``Model("path/to/box.gear")`` or :meth:`Model.from_file` compiles a
    ``.gear`` file (simulated through the interpreter, no Rust toolchain
    needed). As on the command line, a spec that exists as a file, or has a
    directory separator or an extension, is a path; anything else must be a
    built-in name. A model that does not compile raises :class:`ValueError`
    with every diagnostic (``file:line:col`` and a caret).
    """

    def __init__(self, spec: PathLike = "nine-speed") -> None:
        """Loads the built-in model or ``.gear`` file ``spec`` (see the class docs)."""
        text = os.fspath(spec)
        if _native.NativeModel.looks_like_path(text):
            self._native = _native.NativeModel.from_file(text)
        else:
            self._native = _native.NativeModel.built_in(text)

    @classmethod
    def from_file(cls, path: PathLike) -> "Model":
        """Reads and compiles the ``.gear`` file ``path``."""
        model = cls.__new__(cls)
        model._native = _native.NativeModel.from_file(os.fspath(path))
        return model

    @classmethod
    def from_source(cls, source: str, file_name: str = "<string>") -> "Model":
        """Compiles ``.gear`` text; ``file_name`` names it in diagnostics."""
        model = cls.__new__(cls)
        model._native = _native.NativeModel.from_source(source, file_name)
        return model

    @property
    def name(self) -> str:
        """``nine-speed`` for a built-in model, the declared model name otherwise."""
        return self._native.name

    @property
    def origin(self) -> str:
        """Where the model came from: the file path, or ``built-in model `name```."""
        return self._native.origin

    @property
    def engine(self) -> str:
        """How it is simulated: ``compiled`` (generated code) or ``interpreted``."""
        return self._native.engine

    def listing(self) -> str:
        """The equation listing, as ``orrery equations`` prints it."""
        return self._native.listing()

    def parameters(self) -> pd.DataFrame:
        """The model's parameters (index ``name``; columns ``unit``, ``value`` as declared).

        These names are what :meth:`simulate`'s ``params`` and a sweep's
        varied quantities set.
        """
        rows = self._native.parameters()
        frame = pd.DataFrame(rows, columns=["name", "unit", "value"])
        return frame.set_index("name")

    def ratios(self, all_combinations: bool = False) -> pd.DataFrame:
        """The ratio table, as ``orrery ratios`` prints it.

        One row per gear of the shift matrix (index ``gear``), or with
        ``all_combinations=True`` per combination of shift elements leaving
        one degree of freedom. Columns: ``elements`` (engaged shift elements,
        a list), ``ratio`` (input over output speed; NaN where undefined),
        ``dof`` (degrees of freedom) and ``idle`` (engaged elements that carry
        no torque, a list).
        """
        rows = json.loads(self._native.ratios_json(all_combinations))["gears"]
        frame = pd.DataFrame(
            {
                "gear": pd.Series([r["name"] for r in rows], dtype=str),
                "elements": [r["elements"] for r in rows],
                "ratio": np.array(
                    [np.nan if r["ratio"] is None else r["ratio"] for r in rows],
                    dtype=np.float64,
                ),
                "dof": np.array([r["dof"] for r in rows], dtype=np.int64),
                "idle": [r["idle"] for r in rows],
            }
        )
        return frame.set_index("gear")

    def statics(self) -> pd.DataFrame:
        """Static torques per unit input torque in every gear, as ``orrery statics`` prints them.

        Lossless equilibrium (system (2) with J*dω/dt = 0) with unit torque on
        the input and the load on the output. One row per gear (index
        ``gear``). Columns: ``ratio``, ``dof``, ``engaged`` and ``idle``
        (lists of shift elements), one column per shift element (its torque T,
        acting +T on its ``to`` member: NaN where it is not engaged, 0 where
        it is engaged but idle), ``output`` (the load torque at the output:
        the ratio), ``fixed.<member>`` for each fixed member (the torque the
        housing exerts on it), ``<set>.sun``, ``<set>.carrier``, ``<set>.ring``
        for each gear set (torques it exerts on its members), and ``note`` (why a gear
        has no equilibrium, else empty). Everything NaN in a gear without a
        unique equilibrium.
        """
        gears = json.loads(self._native.statics_json())["gears"]
        element_names: List[str] = []
        set_names: List[str] = []
        for g in gears:
            for name in g["engaged"]:
                if name not in element_names:
                    element_names.append(name)
            for name in g["gearsets"]:
                if name not in set_names:
                    set_names.append(name)
        records = []
        for g in gears:
            rec: Dict[str, Any] = {
                "gear": g["name"],
                "ratio": np.nan if g["ratio"] is None else g["ratio"],
                "dof": g["dof"],
                "engaged": g["engaged"],
                "idle": g["idle"],
            }
            torques = g["elements"]
            for name in element_names:
                rec[name] = torques.get(name, np.nan)
            rec["output"] = np.nan if g["output"] is None else g["output"]
            for name, t in g.get("fixed", {}).items():
                rec[f"fixed.{name}"] = t
            sets = g["gearsets"]
            for name in set_names:
                t = sets.get(name, {})
                for part in ("sun", "carrier", "ring"):
                    rec[f"{name}.{part}"] = t.get(part, np.nan)
            rec["note"] = g.get("note") or ""
            records.append(rec)
        frame = pd.DataFrame.from_records(records)
        frame["gear"] = frame["gear"].astype(str)
        frame["note"] = frame["note"].astype(str)
        return frame.set_index("gear")

    def efficiency(self) -> pd.DataFrame:
        """Static efficiency of every gear, as ``orrery efficiency`` prints it.

        Each gear set's basic efficiency eta0 applied in the direction of the
        power through its sun-ring train (seen from its carrier) in the
        statics. One row per gear (index ``gear``). Columns: ``ratio``,
        ``efficiency`` (output over input power), ``output`` (output torque
        per unit input torque, with the losses), and for each gear set
        ``<set>.flow`` (``lossless``, ``idle``, ``sun drives``, ``sun
        driven``), ``<set>.through`` (power through the train per unit input
        power) and ``<set>.loss`` (power lost per unit input power).
        """
        gears = json.loads(self._native.efficiency_json())["gears"]
        records = []
        for g in gears:
            rec: Dict[str, Any] = {
                "gear": g["name"],
                "ratio": np.nan if g["ratio"] is None else g["ratio"],
                "efficiency": np.nan if g["efficiency"] is None else g["efficiency"],
                "output": np.nan if g["output"] is None else g["output"],
            }
            for name, s in g["sets"].items():
                rec[f"{name}.flow"] = s["flow"]
                rec[f"{name}.through"] = s["through"]
                rec[f"{name}.loss"] = s["loss"]
            records.append(rec)
        frame = pd.DataFrame.from_records(records)
        frame["gear"] = frame["gear"].astype(str)
        return frame.set_index("gear")

    def simulate(
        self,
        scenario: Optional[PathLike] = None,
        params: Optional[Mapping[str, float]] = None,
    ) -> pd.DataFrame:
        """Simulates a scenario and returns every sampled column.

        ``scenario`` is a built-in scenario name (see
        :func:`built_in_scenarios`), ``"run-up"`` (generated for any model
        with a shift matrix) or the path of a scenario TOML file; ``None``
        runs what ``orrery simulate`` runs (``full-throttle`` on the
        nine-speed, the run-up otherwise). ``params`` sets model parameters
        by name for this run (see :meth:`parameters`; each is checked against
        its bound).

        The frame has one row per sample, column ``t`` (s) first, then the
        states, inputs and outputs with the names of ``results.csv``.
        ``frame.attrs`` holds ``units`` (column -> unit), ``events`` (lock,
        unlock, shift_start, shift_end, gear, ...: a list of dicts with ``t``,
        ``kind``, ``subject``, ``detail``), ``stats`` (integrator statistics),
        ``energy_audit`` (the energy balance, or None), ``scenario``,
        ``description``, ``model``, ``engine`` and ``duration_s``.

        Raises :class:`ValueError` for an unknown scenario, a scenario that
        does not fit the model or a bad parameter, :class:`RuntimeError` if
        the integration fails.
        """
        spec = None if scenario is None else os.fspath(scenario)
        pairs = [] if params is None else [(str(k), float(v)) for k, v in params.items()]
        columns, data, meta_json = self._native.simulate(spec, pairs)
        names = [name for name, _ in columns]
        frame = pd.DataFrame(
            {name: np.asarray(values, dtype=np.float64) for name, values in zip(names, data)},
            columns=names,
        )
        meta = json.loads(meta_json)
        frame.attrs.update(meta)
        frame.attrs["units"] = {name: unit for name, unit in columns}
        return frame

    def __repr__(self) -> str:
        """``orrery.Model('nine-speed', compiled)``."""
        return f"orrery.Model({self.name!r}, {self.engine})"


#: pandas dtypes of the sweep column kinds.
_DTYPES = {"int": np.int64, "float": np.float64, "text": str}


def rows_to_frame(columns: Sequence[Tuple[str, str]], values: Sequence[Sequence[Any]]) -> pd.DataFrame:
    """A sweep's rows as a frame with typed columns.

    ``columns`` are (name, kind) pairs (kind ``int``, ``float`` or ``text``)
    and ``values`` one sequence per column. Int becomes int64, Float float64
    (None -> NaN), Text pandas' string type (``str``). Used by :meth:`Sweep.run`
    and :mod:`orrery.dask` so both give the same dtypes.
    """
    data = {}
    for (name, kind), column in zip(columns, values):
        if kind == "float":
            data[name] = pd.Series(
                np.array([np.nan if v is None else v for v in column], dtype=np.float64)
            )
        elif kind == "int":
            data[name] = pd.Series(np.array(column, dtype=np.int64))
        elif kind == "text":
            data[name] = pd.Series(list(column), dtype=str)
        else:
            raise ValueError(f"unknown column kind {kind!r} of column {name!r}")
    return pd.DataFrame(data, columns=[name for name, _ in columns])


class Sweep:
    """A calibration sweep: one model and base scenario, varied quantities, one row per run.

    ``Sweep(path)`` reads and checks the sweep TOML file (paths in it are
    relative to its directory); a bad file raises :class:`ValueError`
    naming the file, key and what was expected. Runs are numbered
    ``0 .. len(sweep) - 1``; a run that fails is a row with status
    ``failed`` and its error message, never an exception.
    """

    def __init__(self, path: PathLike) -> None:
        """Loads the sweep file ``path``."""
        self._path = os.path.abspath(os.fspath(path))
        self._native = _native.NativeSweep.from_file(self._path)

    @property
    def path(self) -> str:
        """The sweep file's absolute path."""
        return self._path

    @property
    def name(self) -> str:
        """The sweep's name."""
        return self._native.name

    @property
    def columns(self) -> List[Tuple[str, str]]:
        """(name, kind) of every column, ``run`` first; kind is ``int``, ``float`` or ``text``."""
        return list(self._native.columns)

    @property
    def varied(self) -> List[str]:
        """The varied quantities, in file order."""
        return list(self._native.varied)

    @property
    def grid_shape(self) -> Optional[List[int]]:
        """For a full grid, the number of values of each varied quantity; else None."""
        shape = self._native.grid_shape
        return None if shape is None else list(shape)

    @property
    def fingerprint(self) -> str:
        """A digest of everything that decides the rows (sweep, model and scenario text)."""
        return self._native.fingerprint

    def __len__(self) -> int:
        """The number of runs."""
        return len(self._native)

    def run(
        self, indices: Optional[Iterable[int]] = None, jobs: Optional[int] = None
    ) -> pd.DataFrame:
        """Runs ``indices`` (all runs if None) on ``jobs`` threads (all cores if None).

        Returns one row per run in the order of ``indices``, with the
        sweep's typed columns (see :func:`rows_to_frame`). The GIL is
        released while the runs go. Raises :class:`ValueError` for an index
        out of range.
        """
        idx = None if indices is None else [int(i) for i in indices]
        if idx is not None and any(i < 0 for i in idx):
            raise ValueError(f"run indices must be >= 0: got {min(idx)}")
        values = self._native.run(idx, jobs)
        return rows_to_frame(self.columns, values)

    def run_to(
        self, out_dir: PathLike, jobs: Optional[int] = None, fresh: bool = False
    ) -> pd.DataFrame:
        """Runs the sweep into the store in ``out_dir``, exactly as ``orrery sweep --out out_dir`` does.

        The store is a directory: ``sweep.json`` (name, fingerprint,
        columns), ``rows/part-NNNNNN.parquet`` (rows committed in atomic
        batches while the sweep runs) and, at the end, ``rows.csv``. A store
        that already holds this sweep is resumed (its runs are skipped); a
        store of another sweep (or of this file after an edit) raises
        :class:`ValueError` unless ``fresh=True``, which deletes it first.
        Runs go on ``jobs`` threads (all cores if None) with the GIL
        released.

        Returns every row of the store sorted by run (typed as
        :meth:`run`); ``frame.attrs["outcome"]`` says how many runs were
        run now, skipped, failed, and the parts written.
        """
        outcome, values = self._native.run_to(os.fspath(out_dir), jobs, fresh)
        frame = rows_to_frame(self.columns, values)
        frame.attrs["outcome"] = json.loads(outcome)
        return frame

    def __repr__(self) -> str:
        """``orrery.Sweep('/path/sweep.toml', N runs)``."""
        return f"orrery.Sweep({self._path!r}, {len(self)} runs)"


def read_store(out_dir: PathLike) -> pd.DataFrame:
    """The rows of a sweep store (written by ``orrery sweep``, :meth:`Sweep.run_to` or
    :func:`orrery.dask.run_sweep`), sorted by run, typed as :meth:`Sweep.run`.

    Reads the committed parts, so it works on an unfinished store too.
    pandas reads the same parts directly: ``pd.read_parquet(out_dir + "/rows")``.
    """
    columns, values = _native.read_store(os.fspath(out_dir))
    return rows_to_frame(list(columns), values)
