"""Vehicle parameter sets: TOML files with one provenance note per value.

A file holds an optional ``base`` (the name of a shipped set or a path), the
``vehicle`` it describes ("13dof": suspended, or "3dof": unsuspended; inherited
from the base, required without one) and a ``[values]`` table. Each value is a
number or ``{value = .., note = ".."}``, inside the physical range of its field
(`FIELDS`: "range").
Fields follow the paper's symbols in SI units (kg, kg·m², N/m, N·s/m, N·m/rad,
N·m·s/rad, m). See ``docs/model.md`` for every interpretation of Table 3.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ._errors import SkidderError, quoted
from ._seat import Seat, seat_from_table

__all__ = ["Params", "ParameterError", "load_params", "shipped_sets", "PARAMS_DIR", "FIELDS",
           "VEHICLES"]

PARAMS_DIR = Path(__file__).resolve().parent / "params"
VEHICLES = ("13dof", "3dof")


class ParameterError(SkidderError):
    """A parameter file or value is invalid; the message names the field."""


# Physical range per unit, wide enough for any wheeled vehicle from a toy to a
# mining truck and narrow enough that the linear algebra stays in floating point:
# a stiffness of 1e300 N/m (or a mass of 1e-300 kg) makes every mode frequency
# overflow and every response underflow to 0, and would print rms 0.000.
RANGES = {
    "kg": (1e-3, 1e6), "kg*m^2": (1e-6, 1e8),
    "N/m": (1e-6, 1e12), "N*m/rad": (1e-6, 1e12),
    "N*s/m": (0.0, 1e8), "N*m*s/rad": (0.0, 1e8),
    "m": (-100.0, 100.0),
}


# kind: "pos" (> 0), "nonneg" (>= 0), "any" (finite); each also inside RANGES[unit]
def _f(unit: str, kind: str, doc: str):
    return field(metadata={"unit": unit, "kind": kind, "doc": doc, "range": RANGES[unit]})


@dataclass(frozen=True)
class Params:
    """One vehicle. Symbols as in the paper (Table 3, Appendix); SI units.

    ``notes`` maps each field to its provenance note; ``source`` names the file(s).
    """

    # masses and inertias
    ms: float = _f("kg", "pos", "sprung mass m'_s (13-DOF) or whole vehicle mass (3-DOF)")
    Ixx: float = _f("kg*m^2", "pos", "sprung-mass roll inertia about its cg")
    Iyy: float = _f("kg*m^2", "pos", "sprung-mass pitch inertia about its cg")
    mur: float = _f("kg", "pos", "rear axle (unsprung) mass")
    Ir: float = _f("kg*m^2", "pos", "rear axle roll inertia")
    m3: float = _f("kg", "pos", "right suspension link mass")
    m4: float = _f("kg", "pos", "left suspension link mass")
    I3: float = _f("kg*m^2", "pos", "right link roll inertia")
    I4: float = _f("kg*m^2", "pos", "left link roll inertia")
    # torsio-elastic suspension (per link)
    kz: float = _f("N/m", "pos", "suspension vertical (radial) stiffness")
    ky: float = _f("N/m", "pos", "suspension lateral (radial) stiffness")
    kt: float = _f("N*m/rad", "pos", "suspension torsional stiffness")
    cz: float = _f("N*s/m", "nonneg", "suspension vertical damping")
    cy: float = _f("N*s/m", "nonneg", "suspension lateral damping")
    ct: float = _f("N*m*s/rad", "nonneg", "suspension torsional damping")
    # tires (each)
    KT: float = _f("N/m", "pos", "tire vertical stiffness K_Ti")
    CT: float = _f("N*s/m", "nonneg", "tire vertical damping C_Ti")
    KTY_front: float = _f("N/m", "pos", "front tire lateral stiffness K_TYi, i=1,2")
    KTY_rear: float = _f("N/m", "pos", "rear tire lateral stiffness K_TYi, i=3,4")
    CTY: float = _f("N*s/m", "nonneg", "tire lateral damping C_TYi")
    # geometry
    WB1: float = _f("m", "pos", "front axle ahead of the sprung-mass cg")
    WB2: float = _f("m", "pos", "rear axle behind the sprung-mass cg")
    T: float = _f("m", "pos", "tire lateral moment arm (the paper's 'half track')")
    R: float = _f("m", "pos", "wheel radius: axle centre above the ground")
    h: float = _f("m", "nonneg", "sprung-side bushings below the sprung-mass cg")
    h1: float = _f("m", "nonneg", "axle-side bushings above the axle centre")
    L0: float = _f("m", "pos", "suspension link lateral length")
    L1: float = _f("m", "nonneg", "sprung-side bushing lateral offset from the centre line")
    lx: float = _f("m", "any", "seat base ahead of the sprung-mass cg")
    ly: float = _f("m", "any", "seat base to the right of the centre line")
    # cab and instruments (Fig. 5, Eqs. 6-7, 16)
    cab_floor_z: float = _f("m", "any", "cab floor above the sprung-mass cg")
    seat_height: float = _f("m", "nonneg", "seat surface above the cab floor (h of Eq. 7)")
    B: float = _f("m", "pos", "lateral spacing of accelerometers 5 and 6")
    L: float = _f("m", "pos", "longitudinal spacing of accelerometers 3 and 5")
    acc_front_x: float = _f("m", "any", "accelerometers 5, 6 ahead of the sprung-mass cg")

    vehicle: str = "13dof"   # which model the set describes: "13dof" or "3dof"
    # the operator's seat on the cab floor at (lx, ly); None: no seat (the floor model)
    seat: Seat | None = None
    name: str = field(default="", compare=False)
    source: str = field(default="", compare=False)
    notes: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def WB(self) -> float:
        """Wheelbase WB1 + WB2, m."""
        return self.WB1 + self.WB2

    def replace(self, **changes) -> "Params":
        """A copy with some values changed, validated like a loaded file.

        ``vehicle=`` re-labels the set (e.g. composite values for the 3-DOF model);
        ``seat=`` takes a `Seat`, a shipped seat's name or path, or None / "none"."""
        vehicle = changes.pop("vehicle", self.vehicle)
        _check_vehicle(vehicle, "replace()")
        seat = changes.pop("seat", self.seat)
        if seat is not None and not isinstance(seat, Seat):
            seat = seat_from_table(seat, where="replace(): seat")
        bad = set(changes) - set(FIELDS)
        if bad:
            name = sorted(bad)[0]
            raise ParameterError(_unknown_msg(name, "replace()"))
        for k, v in changes.items():
            _check_value(k, v, "replace()")
        notes = dict(self.notes)
        notes.update({k: "set in code" for k in changes})
        return dataclasses.replace(self, notes=notes, vehicle=vehicle, seat=seat,
                                   **{k: float(v) for k, v in changes.items()})

    def require(self, vehicle: str, what: str) -> None:
        """Raise `ParameterError` unless this set describes ``vehicle``."""
        if self.vehicle != vehicle:
            hint = ("the unsuspended vehicle, e.g. table3-unsuspended" if vehicle == "3dof"
                    else "the suspended vehicle, e.g. table3")
            raise ParameterError(
                f"params: {self.name or 'this set'!r} describes the {self.vehicle} vehicle "
                f"(vehicle = {self.vehicle!r}); {what} needs a {vehicle} set ({hint})")

    def as_dict(self) -> dict[str, float]:
        """Numeric fields only, in SI units."""
        return {k: getattr(self, k) for k in FIELDS}


FIELDS: dict[str, dict] = {
    f.name: dict(f.metadata) for f in dataclasses.fields(Params) if f.metadata
}


def shipped_sets() -> list[str]:
    """Names of the parameter sets shipped with the package."""
    return sorted(p.stem for p in PARAMS_DIR.glob("*.toml"))


def _unknown_msg(name: str, where: str) -> str:
    close = difflib.get_close_matches(name, list(FIELDS), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{where}: unknown parameter {name!r}{hint}"


def _check_vehicle(value, where: str) -> None:
    if value not in VEHICLES:
        raise ParameterError(f"{where}: vehicle = {value!r}; expected one of "
                             + ", ".join(map(repr, VEHICLES)))


def _check_value(name: str, value, where: str) -> None:
    kind = FIELDS[name]["kind"]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(
            f"{where}: {name} = {value!r} must be a number ({FIELDS[name]['unit']})")
    if not math.isfinite(value):
        raise ParameterError(f"{where}: {name} = {value!r} must be finite")
    if kind == "pos" and value <= 0:
        raise ParameterError(f"{where}: {name} = {value!r} must be > 0 ({FIELDS[name]['unit']})")
    if kind == "nonneg" and value < 0:
        raise ParameterError(f"{where}: {name} = {value!r} must be >= 0 ({FIELDS[name]['unit']})")
    lo, hi = FIELDS[name]["range"]
    if not lo <= value <= hi:
        raise ParameterError(
            f"{where}: {name} = {value!r} {FIELDS[name]['unit']} is outside the physical range "
            f"{lo:g} .. {hi:g} {FIELDS[name]['unit']} ({FIELDS[name]['doc']})")


def _resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists() or "/" in str(name_or_path):
        if not p.is_file():
            raise ParameterError(f"params: file {str(p)!r} does not exist")
        return p
    shipped = PARAMS_DIR / f"{name_or_path}.toml"
    if not shipped.is_file():
        close = difflib.get_close_matches(str(name_or_path), shipped_sets(), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ParameterError(
            f"params: {str(name_or_path)!r} is neither a file nor a shipped set "
            f"({', '.join(shipped_sets())}){hint}")
    return shipped


def _read(path: Path, chain: tuple[Path, ...]) -> tuple[dict, dict, list[str]]:
    """Values, notes and the list of source files, base first."""
    where = path.name
    if path.resolve() in chain:
        raise ParameterError(f"{where}: base chain loops back to {path.name!r}")
    try:
        # utf-8-sig: a file saved by an editor that writes a byte-order mark reads too
        doc = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{where}: not a UTF-8 text file (byte {exc.start}: "
                             f"{exc.object[exc.start:exc.start + 1]!r}); expected TOML") from None
    except OSError as exc:
        raise ParameterError(f"{where}: cannot read: {exc.strerror}") from None
    extra = set(doc) - {"base", "name", "description", "vehicle", "values", "seat"}
    if extra:
        raise ParameterError(
            f"{where}: unknown top-level key {sorted(extra)[0]!r}; expected base, name, "
            "description, vehicle, [values], seat")
    values: dict = {}
    notes: dict = {}
    sources: list[str] = []
    if "base" in doc:
        base = doc["base"]
        if not isinstance(base, str):
            raise ParameterError(f"{where}: base = {base!r} must be a set name or a path")
        # a shipped name wins; otherwise a path relative to this file
        looks_like_path = base.endswith(".toml") or "/" in base
        try:
            base_path = _resolve(path.parent / base if looks_like_path else base)
        except ParameterError as exc:
            raise ParameterError(f"{where}: base {base!r}: {exc}") from None
        values, notes, sources = _read(base_path, chain + (path.resolve(),))
    if "vehicle" in doc:
        _check_vehicle(doc["vehicle"], where)
        values["vehicle"] = doc["vehicle"]
    if "seat" in doc:
        # "none", a seat's name or path (relative to this file), or a [seat] table
        values["seat"] = seat_from_table(doc["seat"], where=f"{where}: seat",
                                         relative_to=path.parent)
    table = doc.get("values", {})
    if not isinstance(table, dict):
        raise ParameterError(f"{where}: [values] must be a table")
    for key, raw in table.items():
        if key not in FIELDS:
            raise ParameterError(_unknown_msg(key, where))
        if isinstance(raw, dict):
            bad = set(raw) - {"value", "note", "unit"}
            if bad or "value" not in raw:
                raise ParameterError(
                    f"{where}: {key} must be a number or {{value = .., note = \"..\"}}")
            if "unit" in raw and raw["unit"] != FIELDS[key]["unit"]:
                raise ParameterError(
                    f"{where}: {key} unit {raw['unit']!r} differs from the expected "
                    f"{FIELDS[key]['unit']!r} (values are SI)")
            value, note = raw["value"], raw.get("note", f"set in {where}")
            if not isinstance(note, str):
                raise ParameterError(f"{where}: {key}.note: {quoted(note)} "
                                     f"({type(note).__name__}); expected text (a provenance note)")
        else:
            value, note = raw, f"set in {where}"
        _check_value(key, value, where)
        values[key] = float(value)
        notes[key] = note
    return values, notes, sources + [str(path)]


def load_params(name_or_path: str | Path = "table3") -> Params:
    """Load a shipped parameter set by name, or a TOML file by path.

    Parameters
    ----------
    name_or_path : str or Path
        ``"table3"``, ``"table3-unsuspended"``, ... (see `shipped_sets`) or a path
        to a ``.toml`` file, which may name a ``base`` and override any value.

    Returns
    -------
    Params
        Frozen; every field in SI units, ``notes`` holds the provenance per field.

    Raises
    ------
    ParameterError
        Unknown or missing keys, bad types, non-finite or out-of-range values,
        a missing base; the message names the field and what was expected.
    """
    path = _resolve(name_or_path)
    values, notes, sources = _read(path, ())
    if "vehicle" not in values:
        raise ParameterError(f"{path.name}: vehicle: missing; a set without a base states the "
                             "model it describes: vehicle = \"13dof\" or \"3dof\"")
    vehicle = values.pop("vehicle")
    seat = values.pop("seat", None)
    missing = [k for k in FIELDS if k not in values]
    if missing:
        raise ParameterError(
            f"{path.name}: missing parameter {missing[0]!r} ({FIELDS[missing[0]]['doc']}, "
            f"{FIELDS[missing[0]]['unit']})" + (f" and {len(missing) - 1} more" if len(missing) > 1 else ""))
    return Params(**values, vehicle=vehicle, seat=seat, name=path.stem, source=" <- ".join(reversed(sources)), notes=notes)
