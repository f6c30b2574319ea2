"""geared_rotor_monitor from Python: geared-rotor models, modes, Campbell diagrams,
critical speeds and separation margins, responses, and offline monitor replays.

The same Rust code as the ``geared_rotor_monitor`` command line runs underneath:
every analysis returns what the CLI prints with ``--format json`` (the same keys,
units in the names: ``frequency_hz``, ``speed_rpm``, ``load_nm``), as a
:class:`Result` — a ``dict`` with attribute access — in which every list of numbers
is a ``numpy.ndarray`` (``float64``; a JSON ``null``, a non-finite number, is NaN).

>>> import geared_rotor_monitor as grm
>>> rig = grm.Model.from_file("config/double_helical_rig.yaml")
>>> modes = rig.modal(3000.0, modes=12)
>>> modes.modes[0].frequency_hz

Long computations release the GIL, run on the library's own threads, and stop
waiting at Ctrl-C (``KeyboardInterrupt``; the computation finishes in the
background and its result is dropped). Errors are :class:`GearedRotorMonitorError`
subclasses carrying the text the CLI prints.
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from . import _native
from ._native import (
    AnalysisError,
    BagError,
    GearedRotorMonitorError,
    ModelError,
    ParamsError,
)

__version__ = _native.__version__

__all__ = [
    "AnalysisError",
    "BagError",
    "Engine",
    "GearedRotorMonitorError",
    "Model",
    "ModelError",
    "ParamsError",
    "ReplayResult",
    "Result",
    "replay",
]


class Result(dict):
    """A result as the CLI's JSON gives it: a dict whose keys are also attributes,
    number lists as numpy arrays."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __dir__(self) -> Iterable[str]:
        return list(self.keys()) + list(super().__dir__())


def _is_number(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _convert(value: Any) -> Any:
    """JSON value -> Result / numpy arrays (lists of numbers, and lists of equal-length
    lists of numbers, become float arrays; null is NaN)."""
    if isinstance(value, dict):
        return Result((k, _convert(v)) for k, v in value.items())
    if isinstance(value, list):
        if value and all(_is_number(v) for v in value) and any(v is not None for v in value):
            return np.array([math.nan if v is None else v for v in value], dtype=np.float64)
        if (
            value
            and all(isinstance(v, list) and v and all(_is_number(x) for x in v) for v in value)
            and len({len(v) for v in value}) == 1
        ):
            return np.array(
                [[math.nan if x is None else x for x in v] for v in value], dtype=np.float64
            )
        return [_convert(v) for v in value]
    return value


def _result(text: str) -> Result:
    return _convert(json.loads(text))


def _convert_traces(d: dict) -> Result:
    return Result((k, _convert_traces(v) if isinstance(v, dict) else v) for k, v in d.items())


def _opt(v: float | None) -> float | None:
    return None if v is None else float(v)


class Model:
    """A validated machine description (the machine-file schema; see the README).

    Build one with :meth:`from_file`, :meth:`from_dict` or :meth:`from_yaml`; change
    numbers by field path with :meth:`with_changes`; run analyses with its methods.
    A model is immutable.
    """

    __slots__ = ("_native",)

    def __init__(self, native: _native.Model):
        self._native = native

    # ---- construction -------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> "Model":
        """Reads and validates a machine file (YAML). Raises :class:`ModelError`
        naming the file and the field path of a bad value."""
        return cls(_native.Model.from_file(os.fspath(path)))

    @classmethod
    def from_yaml(cls, text: str, source: str = "<string>") -> "Model":
        """Parses and validates machine-file text; ``source`` names it in errors."""
        return cls(_native.Model.from_yaml(text, source))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], source: str = "<dict>") -> "Model":
        """A model from the machine-file schema as dicts and lists (what
        :meth:`to_dict` gives), with the same validation and the same field-path
        messages as the file loader (``<dict>: bearings[0].kxx_n_per_m: …``)."""
        try:
            text = json.dumps(d, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ModelError(f"{source}: not a machine description of plain numbers, "
                             f"strings, lists and dicts: {e}") from None
        return cls(_native.Model.from_json(text, source))

    def to_dict(self) -> dict[str, Any]:
        """The machine description as plain dicts and lists (the file's schema)."""
        return json.loads(self._native.to_json())

    def to_yaml(self) -> str:
        """The machine description as YAML text."""
        return self._native.to_yaml()

    def with_changes(self, changes: Mapping[str, float]) -> "Model":
        """A new model with the numbers at the field paths replaced, validated again:
        ``rig.with_changes({"bearings[0].kxx_n_per_m": 2e8})`` (the paths of
        ``calibrate``). Raises :class:`ModelError` for a path that holds no number or a
        value the model refuses."""
        return Model(self._native.with_changes([(str(k), float(v)) for k, v in changes.items()]))

    # ---- analyses (each the CLI command's --format json) ---------------
    def modal(
        self,
        speed_rpm: float,
        load_nm: float | None = None,
        modes: int | None = None,
        up_to_hz: float | None = None,
        *,
        shapes: bool = False,
        solver: str = "fast",
        timing: bool = False,
    ) -> Result:
        """Modes at one operating point (``modal``): ``speed_rpm`` of the reference
        (input) shaft, ``load_nm`` its torque (default the rated load); ``modes`` the
        lowest K (rigid-body ones counted), or every mode up to ``up_to_hz`` and the
        next, or all. Each mode: ``frequency_hz``, ``damped_frequency_hz``,
        ``damping_ratio``, ``log_dec``, ``whirl``, ``kind``, energies; ``shapes=True``
        adds each mode's shape per node. ``solver``: ``"fast"`` (the session's verified
        choice) or ``"dense"``."""
        return _result(_native.modal(self._native, float(speed_rpm), _opt(load_nm), modes,
                                     _opt(up_to_hz), solver, shapes, timing))

    def campbell(
        self,
        from_rpm: float | None = None,
        to_rpm: float | None = None,
        steps: int = 101,
        *,
        load_nm: float | None = None,
        orders: Iterable[str] = (),
        modes: int | None = None,
        min_frequency_hz: float = 0.0,
        max_frequency_hz: float | None = None,
        solver: str = "fast",
        timing: bool = False,
    ) -> Result:
        """Campbell diagram (``campbell``): modes tracked by MAC over ``steps`` speeds
        from ``from_rpm`` to ``to_rpm`` (defaults: half the minimum operating speed to
        1.3 × trip); ``speeds_rpm`` and per track ``frequencies_hz`` and
        ``damping_ratios`` as arrays (NaN where the track has no mode), ``veerings``,
        and the ``critical_speeds`` refined on the ``orders`` (default all)."""
        return _result(_native.campbell(self._native, _opt(from_rpm), _opt(to_rpm), int(steps),
                                        _opt(load_nm), list(orders), modes,
                                        float(min_frequency_hz), _opt(max_frequency_hz), solver,
                                        timing))

    def critical_speeds(
        self,
        from_rpm: float | None = None,
        to_rpm: float | None = None,
        steps: int = 101,
        *,
        load_nm: float | None = None,
        orders: Iterable[str] = (),
        max_frequency_hz: float | None = None,
        mesh_force_threshold: float | None = None,
        unbalance_amplification_threshold: float | None = None,
        transmission_error_scale: float = 1.0,
        solver: str = "fast",
    ) -> Result:
        """Critical speeds (``critical-speeds``): every crossing of an excitation order
        with a mode in the speed range, with its API 684 separation margin, the
        required margin, and its severity (whether the order drives the mode)."""
        return _result(_native.critical_speeds(
            self._native, _opt(from_rpm), _opt(to_rpm), int(steps), _opt(load_nm),
            list(orders), _opt(max_frequency_hz), solver, _opt(mesh_force_threshold),
            _opt(unbalance_amplification_threshold), float(transmission_error_scale)))

    def response(
        self,
        from_rpm: float | None = None,
        to_rpm: float | None = None,
        steps: int = 101,
        *,
        unbalances: Iterable[str] = (),
        probes: Iterable[str] = (),
        excitation: str = "unbalance",
        ste_um: Iterable[str] = (),
        gear_sets: Iterable[str] = (),
        ripple: str | None = "cosine",
        load_nm: float | None = None,
        min_peak_fraction: float = 0.01,
    ) -> Result:
        """Forced response over a speed sweep (``response``): ``excitation``
        ``"unbalance"`` (``unbalances`` ``"SHAFT:NODE:G_MM[:PHASE_DEG]"`` seen at
        ``probes`` ``"SHAFT:NODE[:x|y|major]"``: Bode/polar, peaks with API 684 AF and
        margins), ``"mesh"`` (``ste_um`` ``"A[:H]"`` µm and the stiffness ``ripple``
        ``"cosine"``/``"rectangular"``/None: dynamic mesh force and DTE) or ``"both"``."""
        return _result(_native.response(
            self._native, _opt(from_rpm), _opt(to_rpm), int(steps), _opt(load_nm),
            list(unbalances), list(probes), excitation, list(ste_um), list(gear_sets), ripple,
            float(min_peak_fraction)))

    def stability(
        self,
        speed_rpm: float,
        node: str,
        *,
        load_nm: float | None = None,
        q_max: float = 1.0e7,
        steps: int = 41,
    ) -> Result:
        """API 684 level I stability (``stability``): the log dec of the first forward
        mode against cross-coupled stiffness Q (0 … ``q_max`` N/m in ``steps``) added at
        ``node`` (``"SHAFT:NODE"``), at ``speed_rpm``."""
        return _result(_native.stability(self._native, float(speed_rpm), str(node), _opt(load_nm),
                                         float(q_max), int(steps)))

    def simulate(
        self,
        speed_rpm: float,
        duration_s: float,
        *,
        to_rpm: float | None = None,
        load_nm: float | None = None,
        backlash_um: float | None = None,
        ste_um: float = 0.0,
        stiffness_variation: str = "model",
        steps_per_mesh_cycle: float = 40.0,
        probes: Iterable[str] = (),
        settle_fraction: float | None = None,
    ) -> Result:
        """Nonlinear time response (``simulate``): backlash (``backlash_um`` per helix;
        default the model's), time-varying mesh stiffness (``stiffness_variation``
        ``"model"``/``"constant"``/``"rectangular"``/``"contact-line"``), STE
        ``ste_um``, at ``speed_rpm`` or a run-up to ``to_rpm`` over ``duration_s``;
        ``probes`` ``"SHAFT:NODE:DOF"``. The summary: RMS and peak DTE, mesh force,
        contact loss, spectrum peaks; ``traces``: ``time_s``, ``speed_rpm`` and per
        helix ``force_n`` and ``dte_m``, per bearing ``fx_n``/``fy_n``/``fz_n``, per
        probe its displacement (m or rad), all numpy arrays in SI units."""
        text, traces = _native.simulate(
            self._native, float(speed_rpm), float(duration_s), _opt(to_rpm), _opt(load_nm),
            _opt(backlash_um), float(ste_um), stiffness_variation, float(steps_per_mesh_cycle),
            list(probes), _opt(settle_fraction))
        result = _result(text)
        result["traces"] = _convert_traces(traces)
        return result

    def mesh_map(
        self,
        from_rpm: float | None = None,
        to_rpm: float | None = None,
        steps: int = 101,
        *,
        load_nm: float | None = None,
        orders: Iterable[str] = (),
        from_factor: float = 0.5,
        to_factor: float = 1.5,
        factor_steps: int = 11,
        gear_set: str | None = None,
        max_frequency_hz: float | None = None,
        ripple: bool = True,
        solver: str = "fast",
    ) -> Result:
        """Critical speeds against the mean mesh stiffness (``mesh-map``): the model's
        mesh stiffness times ``from_factor`` … ``to_factor`` in ``factor_steps``, and
        each critical speed's band under the stiffness ripple."""
        return _result(_native.mesh_map(
            self._native, _opt(from_rpm), _opt(to_rpm), int(steps), _opt(load_nm), list(orders),
            float(from_factor), float(to_factor), int(factor_steps), gear_set,
            _opt(max_frequency_hz), bool(ripple), solver))

    def convergence(
        self,
        refinements: Iterable[int] = (1, 2, 4),
        *,
        speed_rpm: float | None = None,
        load_nm: float | None = None,
        max_frequency_hz: float | None = None,
    ) -> Result:
        """Mesh convergence (``convergence``): the modes of the model with every shaft
        element split n times, for each n of ``refinements``, against the finest."""
        return _result(_native.convergence(self._native, [int(n) for n in refinements],
                                           _opt(speed_rpm), _opt(load_nm), _opt(max_frequency_hz)))

    def check(self, count_rigid_max_dof: int = 1500) -> Result:
        """What ``check-model`` reports: ``valid``, shafts, nodes, DOF, meshes with
        ratios and geometry, bearings, and (up to ``count_rigid_max_dof`` DOF) the
        rigid-body modes at standstill."""
        return _result(_native.check(self._native, int(count_rigid_max_dof)))

    def calibrate(
        self,
        targets: str | os.PathLike[str],
        params: Iterable[str] = (),
        *,
        speed_rpm: float = 0.0,
        load_nm: float = 0.0,
        max_iterations: int | None = None,
        starts: int | None = None,
        seed: int | None = None,
        pairing: str | None = None,
        dense: bool = False,
    ) -> Result:
        """Fits machine-file numbers (``params``: field paths, or the targets file's
        list) to the measured modes, damping ratios and critical speeds of a targets
        file (``calibrate``). The result has the fit (values with 1σ, identifiability,
        residuals) and ``model``: the calibrated :class:`Model`."""
        with tempfile.TemporaryDirectory(prefix="grm_calibrate_") as tmp:
            name = Path(self.source).name if self.source.endswith((".yaml", ".yml")) else "model.yaml"
            text, updated = _native.calibrate(
                self._native, os.path.join(tmp, name), os.fspath(targets), list(params),
                float(speed_rpm), float(load_nm), max_iterations, starts, seed, pairing, bool(dense))
        result = _result(text)
        result["model"] = Model.from_yaml(updated, source=f"{self.source} (calibrated)")
        return result

    # ---- facts --------------------------------------------------------
    @property
    def name(self) -> str:
        """The model's name."""
        return self._native.name

    @property
    def dof_count(self) -> int:
        """Degrees of freedom of the assembled system."""
        return self._native.dof_count

    @property
    def source(self) -> str:
        """Where the model came from: a file path, ``<dict>`` or ``<string>``."""
        return self._native.source

    def __repr__(self) -> str:
        return f"Model(name={self.name!r}, dof_count={self.dof_count}, source={self.source!r})"


def _overrides(values: Mapping[str, Any]) -> list[tuple[str, str]]:
    """Parameter overrides as the `-p NAME:=VALUE` texts the node reads."""
    out = []
    for k, v in values.items():
        if isinstance(v, bool):
            text = "true" if v else "false"
        elif isinstance(v, (list, tuple)):
            text = "[" + ", ".join(json.dumps(x) for x in v) + "]"
        else:
            text = str(v)
        out.append((str(k), text))
    return out


def _params_files(params: Any) -> list[str]:
    if params is None:
        return []
    if isinstance(params, (str, os.PathLike)):
        return [os.fspath(params)]
    return [os.fspath(p) for p in params]


def _read_margins_csv(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """margins.csv as columns: ``stamp_ns`` as int64, every other column float64
    (an empty cell, no value at that sample, is NaN)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    columns: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        cells = [r[j] if j < len(r) else "" for r in body]
        if name == "stamp_ns":
            columns[name] = np.array([int(c) for c in cells], dtype=np.int64)
        else:
            columns[name] = np.array([float(c) if c else math.nan for c in cells], dtype=np.float64)
    return columns


class ReplayResult(Result):
    """What :func:`replay` found: the report (``transitions``, ``minimum_margins``,
    counts, ``no_verdict``), and ``margins``: margins.csv as numpy columns, or a pandas
    DataFrame when pandas is installed."""


def replay(
    bag: str | os.PathLike[str],
    params: Any = None,
    out_dir: str | os.PathLike[str] | None = None,
    *,
    speed_topic: str | None = None,
    load_topic: str | None = None,
    namespace: str | None = None,
    dataframe: bool | None = None,
    **overrides: Any,
) -> ReplayResult:
    """Replays a recorded rosbag2 bag (directory, ``.mcap`` or ``.db3``) through the
    monitor engine offline, as ``geared_rotor_monitor replay`` does.

    ``params``: a params file or a list of them (as ``--params``); keyword arguments
    override parameters (as ``-p NAME:=VALUE``), e.g. ``model_file="…"``. The output
    bag and margins.csv go to ``out_dir`` (a new temporary directory when None,
    kept; its path is ``result.out_dir``). ``margins`` is a pandas DataFrame when
    pandas is installed (``dataframe=None``) or asked for (``True``), else a dict of
    numpy columns (``False``, or no pandas). Raises :class:`ParamsError` or
    :class:`BagError`.
    """
    if out_dir is None:
        out_dir = tempfile.mkdtemp(prefix="grm_replay_")
        # replay wants a new or empty directory; mkdtemp's is empty.
    report = _result(
        _native.replay_bag(
            os.fspath(bag),
            os.fspath(out_dir),
            _params_files(params),
            _overrides(overrides),
            speed_topic,
            load_topic,
            namespace,
        )
    )
    # The transitions and minimum margins stay lists of records (one per event/pair).
    result = ReplayResult(report)
    margins = _read_margins_csv(report["margins_csv"])
    pd = None
    if dataframe is not False:
        try:
            import pandas as pd  # noqa: PLC0415 (optional dependency)
        except ImportError:
            if dataframe:
                raise GearedRotorMonitorError(
                    "dataframe=True needs pandas (pip install pandas)"
                ) from None
    result["margins"] = Result(margins) if pd is None else pd.DataFrame(margins)
    return result


class Engine:
    """The monitor engine fed sample by sample, as the node feeds it: each call
    returns the outputs it caused (``modal_state``, ``margins``, ``alerts``: the
    message contents as dicts, None when not published).

    ``params``: params file(s); keyword arguments override parameters."""

    def __init__(self, params: Any = None, **overrides: Any):
        self._native = _native.Engine(_params_files(params), _overrides(overrides))

    def on_speed(self, stamp_ns: int, speed_rpm: float) -> Result:
        """A reference-shaft speed sample, rpm, at ROS time ``stamp_ns``."""
        return _result(self._native.on_speed(int(stamp_ns), float(speed_rpm)))

    def on_load(self, stamp_ns: int, load_nm: float) -> Result:
        """A mesh load sample, N·m, at ROS time ``stamp_ns``."""
        return _result(self._native.on_load(int(stamp_ns), float(load_nm)))

    def on_tick(self, now_ns: int) -> Result:
        """The clock at ``now_ns`` (a stale speed input is judged on ticks)."""
        return _result(self._native.on_tick(int(now_ns)))

    def diagnostics(self) -> Result:
        """The engine's diagnostics: ``values`` (key, number text) and ``problems``."""
        return _result(self._native.diagnostics())
