"""A case file, edited by field path and run."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _gearsim
from ._results import ModesResult, Result, SweepResult, run_into

PathLike = Union[str, "os.PathLike[str]"]

# One step of a field path: `meshes[0].ldp.pinion` -> meshes, [0], ldp, pinion (the syntax of
# study files, docs/study.md).
_STEP = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _steps(path: str):
    steps = []
    for piece in path.split("."):
        if not piece:
            raise KeyError(f"{path!r}: empty key")
        for m in _STEP.finditer(piece):
            steps.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
    return steps


class Case:
    """A validated case (``gearsim.load_case``) that can be edited and run.

    Every edit is validated at once, as a case file is: a bad edit raises
    :class:`gearsim.CaseError` naming the field (``error.field``) and leaves the case as it was.
    Relative paths in the case (STE tables) still resolve from the case file's folder.
    """

    def __init__(self, native: "_gearsim.NativeCase"):
        self._native = native

    # -- what it is ------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """The case file it was read from."""
        return Path(self._native.path)

    @property
    def name(self) -> str:
        """The case's name (file stem), as in ``out/<name>/``."""
        return self._native.name

    @property
    def title(self) -> str:
        return self._native.title

    @property
    def mesh_names(self) -> list:
        """The gear meshes' names, in case order (prefixes of the per-mesh CSV columns)."""
        return list(self._native.mesh_names)

    @property
    def speeds_rpm(self) -> np.ndarray:
        """The driver speed grid of ``[analysis]`` (rpm)."""
        return np.asarray(self._native.speeds_rpm, dtype=np.float64)

    def to_dict(self) -> Dict[str, Any]:
        """The case's TOML tree as nested dicts and lists (a copy)."""
        return self._native.to_dict()

    def to_toml(self) -> str:
        """The case as TOML text (the file's own text while it is not edited)."""
        return self._native.to_toml()

    def save(self, path: PathLike) -> Path:
        """Write the case as a TOML file (relative paths in it resolve from the new folder)."""
        path = Path(path)
        path.write_text(self.to_toml(), encoding="utf-8")
        return path

    def get(self, field: str) -> Any:
        """The value at a field path such as ``"meshes[0].static_load_n"``."""
        value: Any = self.to_dict()
        for step in _steps(field):
            try:
                value = value[step]
            except (KeyError, IndexError, TypeError):
                raise KeyError(f"{self.path}: {field}: no such field") from None
        return value

    # -- edits -----------------------------------------------------------------------------
    def set(self, field: str, value: Any) -> "Case":
        """Set the field at ``field`` (created if missing in an existing table); returns self."""
        return self.edit({field: value})

    def remove(self, field: str) -> "Case":
        """Remove the field at ``field`` (it must exist); returns self."""
        return self.edit(remove=[field])

    def edit(self, values: Optional[Mapping[str, Any]] = None, remove: Iterable[str] = ()) -> "Case":
        """Remove the fields ``remove``, then set every ``field: value`` of ``values``, and
        validate once (so edits that are only valid together, such as a module change, can be
        made); returns self. On error nothing is changed."""
        self._native = self._native.edited(_edits(values, remove))
        return self

    def with_edits(self, values: Optional[Mapping[str, Any]] = None, remove: Iterable[str] = ()) -> "Case":
        """A new case with the edits of :meth:`edit`; this one is unchanged."""
        return Case(self._native.edited(_edits(values, remove)))

    def copy(self) -> "Case":
        return Case(self._native)

    __copy__ = copy

    def __deepcopy__(self, memo) -> "Case":
        return Case(self._native)

    def __repr__(self) -> str:
        return f"<gearsim.Case {self.name!r} from {str(self.path)!r}: {self.title}>"

    # -- runs ------------------------------------------------------------------------------
    def modes(self, out: Optional[PathLike] = None, *, campbell_points: int = 31, solver: str = "auto") -> ModesResult:
        """``gearsim modes``: natural frequencies, mode shapes, interference, Campbell diagram.

        ``out``: keep the CSV/SVG files there (as ``--out``); by default a temporary folder.
        """
        return run_into(
            "modes",
            out,
            self.name,
            lambda d: self._native.run_modes(str(d), campbell_points, solver),
            ModesResult,
        )

    def ste(self, out: Optional[PathLike] = None) -> Result:
        """``gearsim ste``: loaded STE, mesh stiffness, load sharing of every mesh with an
        ``[meshes.ldp]`` table, per load (``tables["ste_<mesh>"]``, ...)."""
        return run_into("ste", out, self.name, lambda d: self._native.run_ste(str(d)))

    def sweep(
        self,
        out: Optional[PathLike] = None,
        *,
        speeds: Optional[Sequence[float]] = None,
        harmonics: Optional[int] = None,
        method: Optional[str] = None,
        direction: Optional[str] = None,
        stepped: bool = False,
        confirm: bool = False,
    ) -> SweepResult:
        """``gearsim sweep``: the harmonic-balance speed sweep (DSLR, DTE, bearing forces, ...).

        The options are those of the command: ``speeds`` (rpm, ascending) replaces the case's
        grid (``--speeds``; ``numpy.arange(a, b + s / 2, s)`` is ``--speeds a:b:s``),
        ``harmonics``, ``method`` (``"newton"``, ``"describing_function"``), ``direction``
        (``"forward"``, ``"backward"``, ``"both"``, ``"independent"``: ``--sweep``),
        ``stepped`` and ``confirm``. The case itself is not changed.
        """
        case = self
        overrides: Dict[str, Any] = {}
        if harmonics is not None:
            overrides["analysis.harmonics"] = int(harmonics)
        if method is not None:
            overrides["analysis.method"] = method.replace("-", "_")
        if direction is not None:
            overrides["analysis.sweep"] = direction
        if stepped:
            overrides["analysis.continuation.enabled"] = False
        if overrides:
            case = self.with_edits(overrides)
        grid = _grid(speeds)
        return run_into(
            "sweep",
            out,
            self.name,
            lambda d: case._native.run_sweep(str(d), grid, confirm),
            SweepResult,
        )

    def simulate(
        self,
        speed: Optional[float] = None,
        *,
        out: Optional[PathLike] = None,
        speeds: Optional[Sequence[float]] = None,
        overlay: bool = False,
        bifurcation: bool = False,
        ramp: Optional[Tuple[float, float]] = None,
        duration: float = 1.0,
        periods: Optional[int] = None,
        max_transient: int = 400,
        rtol: float = 1e-7,
        hysteresis: str = "modal",
        truncated: bool = False,
        cutoff_factor: Optional[float] = None,
        participation: Optional[float] = None,
        contact: str = "closed-form",
    ) -> Result:
        """``gearsim simulate``: time integration of the same model. One of:

        * ``speed=RPM``: the steady state (time histories, phase plane, Poincare, spectrum);
        * ``speeds=[...]``: a stepped sweep up and down (``overlay=True`` adds the
          harmonic-balance sweep of the same speeds, as ``--sweep``);
        * ``bifurcation=True``: Poincare samples against speed (``speeds`` or the case's grid);
        * ``ramp=(from_rpm, to_rpm)`` over ``duration`` s: run-up / run-down.

        The other options are the command's (``--periods``, ``--max-transient``, ``--rtol``,
        ``--hysteresis``, ``--truncated``, ``--cutoff-factor``, ``--participation``,
        ``--contact``: ``"closed-form"`` or ``"integrated"``, for ``truncated=True``).
        """
        grid = _grid(speeds)
        return run_into(
            "simulate",
            out,
            self.name,
            lambda d: self._native.run_simulate(
                str(d),
                speed=None if speed is None else float(speed),
                speeds=grid,
                overlay=overlay,
                bifurcation=bifurcation,
                ramp=None if ramp is None else (float(ramp[0]), float(ramp[1])),
                duration=float(duration),
                periods=periods,
                max_transient=max_transient,
                rtol=float(rtol),
                hysteresis=hysteresis,
                truncated=truncated,
                cutoff_factor=cutoff_factor,
                participation=participation,
                contact=contact,
            ),
        )


def _grid(speeds: Optional[Sequence[float]]) -> Optional[list]:
    """A speed grid (rpm) as the native layer takes it."""
    return None if speeds is None else np.asarray(speeds, dtype=np.float64).ravel().tolist()


def _edits(values: Optional[Mapping[str, Any]], remove: Iterable[str]):
    if isinstance(remove, str):
        remove = [remove]
    edits = [(str(f), None) for f in remove]
    for field, value in (values or {}).items():
        if value is None:
            raise TypeError(f"{field}: None has no TOML value; to delete a field pass it in remove=")
        edits.append((str(field), value))
    return edits


def load_case(path: PathLike) -> Case:
    """Read and validate a case file (TOML, docs/case-format.md).

    Raises :class:`gearsim.CaseError` naming the file, line and field, as the command does.
    """
    return Case(_gearsim.NativeCase.load(os.fspath(path)))


def _as_case(case: Union[Case, PathLike]) -> Case:
    return case if isinstance(case, Case) else load_case(case)


def modes(case: Union[Case, PathLike], out: Optional[PathLike] = None, **options) -> ModesResult:
    """``gearsim modes`` on a case or case file (options of :meth:`Case.modes`)."""
    return _as_case(case).modes(out, **options)


def ste(case: Union[Case, PathLike], out: Optional[PathLike] = None) -> Result:
    """``gearsim ste`` on a case or case file."""
    return _as_case(case).ste(out)


def sweep(case: Union[Case, PathLike], out: Optional[PathLike] = None, **options) -> SweepResult:
    """``gearsim sweep`` on a case or case file (options of :meth:`Case.sweep`)."""
    return _as_case(case).sweep(out, **options)


def simulate(case: Union[Case, PathLike], speed: Optional[float] = None, **options) -> Result:
    """``gearsim simulate`` on a case or case file (options of :meth:`Case.simulate`)."""
    return _as_case(case).simulate(speed, **options)
