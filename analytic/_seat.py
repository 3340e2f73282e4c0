"""The operator's seat: a vertical suspension (or cushion) seat and its occupant.

A seat is a suspended mass on a spring and a viscous damper above its base, with
end-stops beyond its free travel and dry friction (both left out of the linear
model, kept for the engine), carrying an occupant that is either a rigid mass or
the one-degree-of-freedom apparent-mass model of Fairley and Griffin (1989).
Seat files are TOML like the vehicle sets: ``[values]`` with
``{value = .., note = ".."}`` per field (``params/seats/*.toml``).

Linear responses on a rigid shaker platform (stops and friction off), all
closed forms of one equation (docs/seat.md, 'The seat alone'):

    (k + jwc - w² m_eff(w)) z_t = (k + jwc) z_p,   m_eff(w) = mass_kg + M_occ(w),

with ``M_occ`` the occupant's apparent mass (``occupant_mass_kg`` for a rigid
occupant). Units SI; frequencies in Hz.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._errors import SkidderError, quoted

__all__ = ["Seat", "SeatError", "SEATS", "SEATS_DIR", "SEAT_FIELDS", "SEAT_KINDS", "OCCUPANTS",
           "load_seat", "seat_from_table", "shipped_seats", "occupant_elements", "occupant_apparent_mass",
           "seat_transmissibility", "seat_apparent_mass", "seat_travel_response",
           "seat_natural_frequency", "FG_RIGID_SHARE", "FG_FREQ_HZ", "FG_DAMPING_RATIO"]

SEATS_DIR = Path(__file__).resolve().parent / "params" / "seats"
SEAT_KINDS = ("suspension", "cushion")
OCCUPANTS = ("rigid", "fairley-griffin")

# Fairley and Griffin (1989), J. Biomech. 22(2) 81-94: the mean apparent mass of 60
# subjects, normalised by its value at 0.5 Hz, fitted by a mass on the seat that does
# not move relative to it plus a mass on a spring and damper, natural angular frequency
# 31.4 rad/s (5 Hz), damping ratio 0.475 (as quoted by the Biomedical Engineering and
# Design Handbook, vol. 1, sec. 11, with its Fig. 11.7). The split of the normalised
# mass, 6 kg of 51.6 kg rigid, is the frequently quoted absolute form (m1 = 6 kg,
# m2 = 45.6 kg); its k = 44 130 N/m, c = 1 485 N s/m would give 4.95 Hz and 0.52, not
# the fitted 0.475: the frequency and damping ratio are taken, the split is not
# confirmed from the paper itself (docs/seat.md, 'Occupant').
#: Share of the occupant's supported mass that moves with the seat top (m1 / (m1 + m2)).
FG_RIGID_SHARE = 6.0 / 51.6
#: Natural frequency of the occupant's suspended mass on the seat, Hz (31.4 rad/s).
FG_FREQ_HZ = 31.4 / (2 * math.pi)
#: Damping ratio of the occupant's suspended mass.
FG_DAMPING_RATIO = 0.475


class SeatError(SkidderError):
    """A seat file or value is invalid; the message names the field, value and expectation."""


def _f(unit: str, kind: str, lo: float, hi: float, doc: str):
    return field(metadata={"unit": unit, "kind": kind, "range": (lo, hi), "doc": doc})


@dataclass(frozen=True)
class Seat:
    """One operator's seat, SI units. See docs/seat.md for every field's meaning.

    The free travel is counted from the static (occupied) position each way. A
    suspension seat is adjusted (its weight adjustment preloads the spring) so that
    the occupant rides at that position; a cushion has no adjustment, so its static
    sag (mass_kg + occupant_mass_kg) g / k_N_m must fit inside its stroke
    travel_up_m + travel_down_m (otherwise the occupant sits on the bottom stop).

    ``notes`` maps each field to its provenance; ``source`` names the file(s).
    """

    name: str = field(compare=False)
    kind: str = _f("", "choice", 0, 0, "'suspension' (spring and damper) or 'cushion' (no suspension)")
    mass_kg: float = _f("kg", "nonneg", 0.0, 1e3, "the seat's suspended mass, moving with the seat top")
    k_N_m: float = _f("N/m", "pos", 1e-3, 1e9, "suspension (or cushion) vertical stiffness")
    c_Ns_m: float = _f("N*s/m", "nonneg", 0.0, 1e7, "suspension (or cushion) vertical damping")
    travel_up_m: float = _f("m", "pos", 0.0, 1.0, "free travel upwards from the static position")
    travel_down_m: float = _f("m", "pos", 0.0, 1.0, "free travel downwards from the static position")
    stop_k_N_m: float = _f("N/m", "nonneg", 0.0, 1e10, "end-stop stiffness (both stops)")
    stop_c_Ns_m: float = _f("N*s/m", "nonneg", 0.0, 1e8, "end-stop damping (both stops)")
    friction_N: float = _f("N", "nonneg", 0.0, 1e5, "dry (Coulomb) friction force of the suspension")
    occupant_mass_kg: float = _f("kg", "nonneg", 0.0, 1e3, "the occupant's mass supported by the seat")
    occupant: str = _f("", "choice", 0, 0, "'rigid' or 'fairley-griffin' (1-DOF apparent mass)")
    source: str = field(default="", compare=False)
    notes: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        for key in SEAT_FIELDS:
            _check_value(key, getattr(self, key), f"seat {self.name or 'in code'!r}")
            if SEAT_FIELDS[key]["kind"] != "choice":
                object.__setattr__(self, key, float(getattr(self, key)))
        _check_seat(self)

    @property
    def supported_mass_kg(self) -> float:
        """mass_kg + occupant_mass_kg: what the spring carries statically, kg."""
        return self.mass_kg + self.occupant_mass_kg

    @property
    def static_sag_m(self) -> float:
        """Sag of the spring under the supported weight from its unloaded length, m:
        (mass_kg + occupant_mass_kg) g / k_N_m."""
        from ._response import GRAVITY
        return self.supported_mass_kg * GRAVITY / self.k_N_m

    def replace(self, **changes) -> "Seat":
        """A copy with some values changed, validated like a loaded file."""
        bad = set(changes) - set(SEAT_FIELDS) - {"name"}
        if bad:
            raise SeatError(_unknown_msg(sorted(bad)[0], "Seat.replace()"))
        notes = dict(self.notes)
        notes.update({k: "set in code" for k in changes})
        return dataclasses.replace(self, notes=notes, **changes)

    def with_inert_mass(self, mass_kg: float) -> "Seat":
        """The same seat carrying a rigid inert mass instead of its occupant (ISO 10326-1's
        damping test uses 75 kg), kg."""
        seat = self.replace(occupant="rigid", occupant_mass_kg=mass_kg)
        notes = dict(seat.notes)
        notes["occupant_mass_kg"] = notes["occupant"] = f"rigid inert mass {mass_kg:g} kg"
        return dataclasses.replace(seat, notes=notes)


SEAT_FIELDS: dict[str, dict] = {
    f.name: dict(f.metadata) for f in dataclasses.fields(Seat) if f.metadata}

_CHOICES = {"kind": SEAT_KINDS, "occupant": OCCUPANTS}


def _unknown_msg(name: str, where: str) -> str:
    close = difflib.get_close_matches(name, list(SEAT_FIELDS), n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return f"{where}: unknown seat field {name!r}{hint}"


def _check_value(name: str, value, where: str) -> None:
    meta = SEAT_FIELDS[name]
    if meta["kind"] == "choice":
        if value not in _CHOICES[name]:
            raise SeatError(f"{where}: {name} = {quoted(value)}; expected one of "
                            + ", ".join(map(repr, _CHOICES[name])))
        return
    unit = meta["unit"]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SeatError(f"{where}: {name} = {quoted(value)} must be a number ({unit})")
    if not math.isfinite(value):
        raise SeatError(f"{where}: {name} = {value!r} must be finite ({unit})")
    if meta["kind"] == "pos" and value <= 0:
        raise SeatError(f"{where}: {name} = {value!r} must be > 0 ({unit}, {meta['doc']})")
    if meta["kind"] == "nonneg" and value < 0:
        raise SeatError(f"{where}: {name} = {value!r} must be >= 0 ({unit}, {meta['doc']})")
    lo, hi = meta["range"]
    if not lo <= value <= hi:
        raise SeatError(f"{where}: {name} = {value!r} {unit} is outside the physical range "
                        f"{lo:g} .. {hi:g} {unit} ({meta['doc']})")


def _check_seat(s: Seat) -> None:
    """The checks between fields (docs/seat.md, 'Bad input')."""
    where = f"seat {s.name or 'in code'!r}"
    if s.occupant == "fairley-griffin" and s.occupant_mass_kg <= 0:
        raise SeatError(f"{where}: occupant_mass_kg = {s.occupant_mass_kg!r} must be > 0 for "
                        "occupant = 'fairley-griffin' (or use occupant = 'rigid')")
    if s.supported_mass_kg <= 0:
        raise SeatError(f"{where}: mass_kg + occupant_mass_kg = {s.supported_mass_kg!r} kg must "
                        "be > 0 (the seat top needs a mass)")
    stroke = s.travel_up_m + s.travel_down_m
    if s.kind == "cushion" and s.static_sag_m > stroke:
        k_min = s.k_N_m * s.static_sag_m / stroke      # the stiffness that sags the whole stroke
        raise SeatError(
            f"{where}: k_N_m = {s.k_N_m:g} N/m sags {s.static_sag_m:.4g} m under the weight of "
            f"mass_kg + occupant_mass_kg = {s.supported_mass_kg:g} kg, beyond the stroke "
            f"travel_up_m + travel_down_m = {stroke:.4g} m: a cushion has no weight adjustment, "
            f"so the occupant would sit on the bottom stop; expected k_N_m >= {k_min:.4g} N/m "
            "or a longer stroke")


# ---------------------------------------------------------------- files

def shipped_seats() -> tuple[str, ...]:
    """Names of the seats shipped with the package (``params/seats/*.toml``)."""
    return tuple(sorted(p.stem for p in SEATS_DIR.glob("*.toml")))


#: Names of the shipped seats.
SEATS = shipped_seats()


def _resolve(name_or_path, relative_to: Path | None = None, where: str = "seat", *,
             none_allowed: bool = False) -> Path:
    """A seat's file: a path, or a shipped seat's; ``none_allowed``: the message lists
    'none' among the choices (where the caller takes it: a vehicle file's ``seat``)."""
    text = str(name_or_path)
    if text.endswith(".toml") or "/" in text or Path(text).is_file():
        p = Path(text)
        if relative_to is not None and not p.is_absolute():
            p = relative_to / p
        if not p.is_file():
            what = "is not a file" if p.exists() else "does not exist"
            raise SeatError(f"{where}: {quoted(str(p), tail=True)} {what}; expected a seat TOML file")
        return p
    shipped = SEATS_DIR / f"{text}.toml"
    if not shipped.is_file():
        close = difflib.get_close_matches(text, SEATS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        choices = ", ".join(SEATS) + (", or 'none'" if none_allowed else "")
        raise SeatError(f"{where}: {quoted(text)} is neither a file nor a shipped seat "
                        f"({choices}){hint}")
    return shipped


def _table(doc: dict, where: str, relative_to: Path | None, chain: tuple) -> tuple[dict, dict, list]:
    """Values, notes and sources of a seat table (a file's top level or a [seat] table)."""
    extra = set(doc) - {"base", "name", "description", "values"}
    if extra:
        raise SeatError(f"{where}: unknown key {sorted(extra)[0]!r} in a seat table; expected "
                        "base, name, description, [values]")
    values: dict = {}
    notes: dict = {}
    sources: list = []
    if "base" in doc:
        base = doc["base"]
        if not isinstance(base, str):
            raise SeatError(f"{where}: base = {quoted(base)} must be a seat name or a path")
        path = _resolve(base, relative_to, f"{where}: base")
        if path.resolve() in chain:
            raise SeatError(f"{where}: base chain loops back to {path.name!r}")
        values, notes, sources = _read(path, chain)
    table = doc.get("values", {})
    if not isinstance(table, dict):
        raise SeatError(f"{where}: [values] must be a table of seat fields")
    for key, raw in table.items():
        if key not in SEAT_FIELDS:
            raise SeatError(_unknown_msg(key, where))
        if isinstance(raw, dict):
            bad = set(raw) - {"value", "note", "unit"}
            if bad or "value" not in raw:
                raise SeatError(f"{where}: {key} must be a value or {{value = .., note = \"..\"}}")
            if "unit" in raw and raw["unit"] != SEAT_FIELDS[key]["unit"]:
                raise SeatError(f"{where}: {key} unit {quoted(raw['unit'])} differs from the "
                                f"expected {SEAT_FIELDS[key]['unit']!r} (values are SI)")
            value, note = raw["value"], raw.get("note", f"set in {where}")
            if not isinstance(note, str):
                raise SeatError(f"{where}: {key}.note = {quoted(note)}; expected text "
                                "(a provenance note)")
        else:
            value, note = raw, f"set in {where}"
        _check_value(key, value, where)
        values[key] = value
        notes[key] = note
    return values, notes, sources


def _read(path: Path, chain: tuple = ()) -> tuple[dict, dict, list]:
    where = path.name
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except tomllib.TOMLDecodeError as exc:
        raise SeatError(f"{where}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise SeatError(f"{where}: not a UTF-8 text file (byte {exc.start}); expected TOML") from None
    except OSError as exc:
        raise SeatError(f"{where}: cannot read: {exc.strerror}") from None
    values, notes, sources = _table(doc, where, path.parent, chain + (path.resolve(),))
    return values, notes, sources + [str(path)]


def _build(values: dict, notes: dict, sources: list, name: str, where: str) -> Seat:
    missing = [k for k in SEAT_FIELDS if k not in values]
    if missing:
        raise SeatError(f"{where}: missing seat field {missing[0]!r} ({SEAT_FIELDS[missing[0]]['doc']}"
                        + (f", {SEAT_FIELDS[missing[0]]['unit']}" if SEAT_FIELDS[missing[0]]['unit'] else "")
                        + ")" + (f" and {len(missing) - 1} more" if len(missing) > 1 else ""))
    return Seat(name=name, source=" <- ".join(reversed(sources)), notes=notes, **values)


def load_seat(name_or_path: str | Path) -> Seat:
    """Load a shipped seat by name, or a seat TOML file by path.

    Parameters
    ----------
    name_or_path : str or Path
        One of `SEATS` (``"suspension"``, ``"cushion"``) or a ``.toml`` path, which may
        name a ``base`` seat and override any value.

    Returns
    -------
    Seat
        Frozen, SI units; ``notes`` holds each value's provenance.

    Raises
    ------
    SeatError
        Unknown name (with a did-you-mean), unknown or missing fields, bad values,
        a cushion whose static sag exceeds its stroke.
    """
    path = _resolve(name_or_path)
    values, notes, sources = _read(path)
    return _build(values, notes, sources, path.stem, path.name)


def seat_from_table(spec, *, where: str = "seat", relative_to: Path | None = None) -> Seat | None:
    """The seat a vehicle file names: ``"none"`` (None), a seat name or path, or a table
    holding what a seat file holds (``base``, ``name``, ``[values]``).

    Returns
    -------
    Seat or None
    """
    if isinstance(spec, str):
        if spec == "none":
            return None
        path = _resolve(spec, relative_to, where, none_allowed=True)
        values, notes, sources = _read(path)
        return _build(values, notes, sources, path.stem, where)
    if isinstance(spec, dict):
        values, notes, sources = _table(spec, where, relative_to, ())
        name = spec.get("name", spec.get("base", "custom"))
        return _build(values, notes, sources + [where], str(name), where)
    raise SeatError(f"{where}: seat = {quoted(spec)}; expected 'none', a shipped seat name "
                    f"({', '.join(SEATS)}), a path or a [seat] table")


# ---------------------------------------------------------------- responses

def occupant_elements(seat: Seat) -> tuple[float, float, float, float]:
    """The occupant as masses and an element: (m_rigid kg, m_moving kg, k N/m, c N·s/m).

    ``rigid``: all of ``occupant_mass_kg`` moves with the seat top (m_moving = k = c = 0).
    ``fairley-griffin``: the supported mass M split as Fairley and Griffin's normalised
    model, m_rigid = `FG_RIGID_SHARE` M, m_moving = M - m_rigid, k = m_moving w0²,
    c = 2 zeta m_moving w0 (w0 = 2 pi `FG_FREQ_HZ`, zeta = `FG_DAMPING_RATIO`): the
    apparent mass scales with the supported mass at fixed frequency and damping ratio,
    as their normalisation by the 0.5 Hz value does.
    """
    M = seat.occupant_mass_kg
    if seat.occupant == "rigid":
        return M, 0.0, 0.0, 0.0
    m1 = FG_RIGID_SHARE * M
    m2 = M - m1
    w0 = 2 * math.pi * FG_FREQ_HZ
    return m1, m2, m2 * w0 * w0, 2 * FG_DAMPING_RATIO * m2 * w0


def occupant_apparent_mass(seat: Seat, f_hz) -> np.ndarray:
    """The occupant's apparent mass on a rigid seat, force / acceleration, kg (complex).

    Parameters
    ----------
    seat : Seat
    f_hz : array_like, Hz (any shape)

    Returns
    -------
    complex ndarray, the shape of ``f_hz``: m_rigid + m_moving (k + jwc)/(k - w² m_moving + jwc).
    """
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    m1, m2, k, c = occupant_elements(seat)
    if m2 == 0.0:
        return np.full(w.shape, m1, dtype=complex)
    kc = k + 1j * w * c
    return m1 + m2 * kc / (kc - w * w * m2)


def _effective_mass(seat: Seat, f_hz):
    w = 2 * np.pi * np.asarray(f_hz, dtype=float)
    m_eff = seat.mass_kg + occupant_apparent_mass(seat, f_hz)
    kc = seat.k_N_m + 1j * w * seat.c_Ns_m
    return w, m_eff, kc, kc - w * w * m_eff


def seat_transmissibility(seat: Seat, f_hz) -> np.ndarray:
    """Seat-top (seat–occupant interface) over platform vertical acceleration, linear.

    The seat alone on a rigid shaker platform, stops and friction off, with the seat's
    occupant model (the occupant's interface force acts back on the seat top):
    T = (k + jwc) / (k + jwc - w² (mass_kg + M_occ(w))).

    Parameters
    ----------
    seat : Seat
    f_hz : array_like, Hz (any shape)

    Returns
    -------
    complex ndarray, the shape of ``f_hz``, dimensionless (1 at 0 Hz).
    """
    _, _, kc, D = _effective_mass(seat, f_hz)
    return kc / D


def seat_apparent_mass(seat: Seat, f_hz) -> np.ndarray:
    """The seat with its occupant as the platform feels it: base force / platform
    acceleration, kg (complex), = (mass_kg + M_occ(w)) T(w); mass_kg + occupant_mass_kg
    at 0 Hz.

    Returns
    -------
    complex ndarray, the shape of ``f_hz``.
    """
    _, m_eff, kc, D = _effective_mass(seat, f_hz)
    return m_eff * kc / D


def seat_travel_response(seat: Seat, f_hz) -> np.ndarray:
    """The seat's travel (seat top minus base, m; positive up) per unit platform
    acceleration (m/s²), linear: -(mass_kg + M_occ(w)) / (k + jwc - w² (mass_kg + M_occ(w))).

    ``-(mass_kg + occupant_mass_kg) / k_N_m`` at 0 Hz (a platform accelerating up
    compresses the seat). Travel PSD = |this|² × platform acceleration PSD.

    Returns
    -------
    complex ndarray, the shape of ``f_hz``, m per (m/s²) = s².
    """
    _, m_eff, _, D = _effective_mass(seat, f_hz)
    return -m_eff / D


def seat_natural_frequency(seat: Seat) -> float:
    """sqrt(k_N_m / (mass_kg + occupant_mass_kg)) / 2 pi, Hz: the suspension's natural
    frequency with the occupant's supported mass taken as rigid."""
    return math.sqrt(seat.k_N_m / seat.supported_mass_kg) / (2 * math.pi)
