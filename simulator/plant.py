"""A running feed section (or a batch of them): the state, what operators set, and readings.

:class:`Plant` owns simulation time (minutes since the start of the run, never the wall
clock), applies the malfunctions through the model's hooks, enforces the signal table's
settable ranges and the controller modes, and reports trips.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from opsynth.simulator.errors import SetpointError
from opsynth.simulator.feed_section import FeedSectionModel, S
from opsynth.simulator.malfunctions import DisturbanceSet, Malfunction
from opsynth.simulator.signals import CONTROLLERS, FEED_SECTION_SIGNALS, SIGNALS_BY_TAG, SignalKind

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


class Mode(StrEnum):
    AUTO = "AUTO"
    MAN = "MAN"


class Plant:
    """``n`` independent feed sections stepped together (n = 1 for a single plant).

    ``malfunctions`` is either one sequence applied to every plant or one sequence per plant.
    Every reading and set value is in the signal table's display unit; arrays have shape (n,).
    """

    def __init__(
        self,
        n: int = 1,
        malfunctions: Sequence[Malfunction] | Sequence[Sequence[Malfunction]] = (),
        model: FeedSectionModel | None = None,
    ) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.model = model or FeedSectionModel()
        self.n = n
        self.t = 0.0
        self.x = self.model.normal_state(n)
        self.inputs = self.model.normal_inputs(n)
        if malfunctions and not isinstance(malfunctions[0], Malfunction):
            per_plant = [list(m) for m in malfunctions]  # type: ignore[arg-type]
            if len(per_plant) != n:
                raise ValueError(f"{len(per_plant)} malfunction lists for {n} plants")
            self.dist = DisturbanceSet.build(per_plant)
        else:
            self.dist = DisturbanceSet.broadcast(list(malfunctions), n)  # type: ignore[arg-type]
        self.tripped = np.zeros(n, dtype=bool)
        self.trip_time = np.full(n, np.nan)
        p_trip = SIGNALS_BY_TAG["V130.P"].trip_hi
        lvl = SIGNALS_BY_TAG["LC130.PV"]
        assert p_trip is not None and lvl.trip_lo is not None and lvl.trip_hi is not None
        self._trip_p = self.model.params.p_atm + 1000.0 * p_trip
        self._trip_level = (lvl.trip_lo / 100.0, lvl.trip_hi / 100.0)

    # ----- time ---------------------------------------------------------------------
    def advance(self, minutes: float) -> None:
        """Run ``minutes`` of simulation time (a whole number of scans)."""
        dt = self.model.params.dt
        steps = round(minutes / dt)
        if steps < 0 or abs(steps * dt - minutes) > 1e-9:
            raise ValueError(f"minutes={minutes} is not a non-negative multiple of dt={dt}")
        model, x, u, dist = self.model, self.x, self.inputs, self.dist
        t = self.t
        lo, hi = self._trip_level
        cap = self.model.params.c_liquid * self.model.params.v_work
        per_minute = max(1, round(1.0 / dt))
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for k in range(steps):
                x = model.step(x, u, dist, t)
                t = self.t + (k + 1) * dt
                p_hi = x[:, S.P] > self._trip_p
                trip = p_hi | (x[:, S.ML] < lo * cap) | (x[:, S.ML] > hi * cap)
                new = trip & ~self.tripped
                if new.any():
                    self.trip_time[new] = t
                    self.tripped |= new
                    logger.info("plants %s tripped at t=%.2f min", np.flatnonzero(new).tolist(), t)
                if (k + 1) % per_minute == 0 or k + 1 == steps:
                    model.check(x, t)
        self.x, self.t = x, t

    # ----- operator actions ---------------------------------------------------------
    def mode(self, controller: str) -> NDArray[np.str_]:
        auto = self._auto(controller)
        return np.where(auto, Mode.AUTO.value, Mode.MAN.value)

    def _auto(self, controller: str) -> NDArray[np.bool_]:
        if controller == "PC130":
            return self.inputs.auto_p
        if controller == "LC130":
            return self.inputs.auto_l
        raise SetpointError(f"unknown controller {controller!r}; valid: {', '.join(CONTROLLERS)}")

    def set_mode(self, controller: str, mode: Mode | str, plants: ArrayLike | None = None) -> None:
        """Switch ``controller`` to AUTO or MAN (bumpless: MAN starts from the current output)."""
        try:
            m = Mode(mode)
        except ValueError:
            raise SetpointError(f"{controller}: mode must be AUTO or MAN, got {mode!r}") from None
        auto = self._auto(controller)
        idx = slice(None) if plants is None else np.asarray(plants)
        if m is Mode.MAN:
            out_col, man = (
                (S.OUTP, self.inputs.man_p)
                if controller == "PC130"
                else (S.OUTL, self.inputs.man_l)
            )
            going_manual = auto[idx].copy()
            sel = np.arange(self.n)[idx][going_manual]
            man[sel] = self.x[sel, out_col]
        auto[idx] = m is Mode.AUTO

    def set(self, tag: str, value: ArrayLike, plants: ArrayLike | None = None) -> None:
        """Set an operator-settable tag (display unit); checks range and controller mode."""
        sig = SIGNALS_BY_TAG.get(tag)
        if sig is None or not sig.settable:
            settable = [s.tag for s in FEED_SECTION_SIGNALS if s.settable]
            raise SetpointError(f"{tag!r} is not settable; settable tags: {', '.join(settable)}")
        assert sig.set_lo is not None and sig.set_hi is not None
        idx = slice(None) if plants is None else np.asarray(plants)
        v = np.broadcast_to(np.asarray(value, dtype=float), np.arange(self.n)[idx].shape)
        if not np.isfinite(v).all() or (v < sig.set_lo).any() or (v > sig.set_hi).any():
            raise SetpointError(
                f"{tag} = {np.asarray(value).tolist()} is outside its settable range "
                f"{sig.set_lo:g}..{sig.set_hi:g} {sig.unit}"
            )
        controller = sig.controller if sig.kind is SignalKind.OUTPUT else None
        if controller is not None and self._auto(controller)[idx].any():
            raise SetpointError(
                f"{tag}: {controller} is in AUTO; switch it to MAN before setting its output"
            )
        p_atm = self.model.params.p_atm
        u = self.inputs
        if tag == "PC130.SV":
            u.sv_p[idx] = p_atm + 1000.0 * v
        elif tag == "LC130.SV":
            u.sv_l[idx] = v / 100.0
        elif tag == "PC130.MV":
            u.man_p[idx] = v / 100.0
        elif tag == "LC130.MV":
            u.man_l[idx] = v / 100.0
        elif tag == "HV130.MV":
            u.hv[idx] = v / 100.0
        else:  # pragma: no cover - the signal table and this mapping are kept together
            raise SetpointError(f"no input behind settable tag {tag!r}")

    # ----- readings -----------------------------------------------------------------
    def read(self, tags: Iterable[str] | None = None) -> dict[str, FloatArray]:
        """Readings in display units, arrays of shape (n,); all tags by default."""
        m, x, u = self.model, self.x, self.inputs
        p_atm = m.params.p_atm
        meas = m.measured(x, self.dist, self.t)
        hooks = m.hooks(self.dist, self.t)
        n = self.n
        out: dict[str, FloatArray] = {
            "PC130.PV": (meas["PC130.PV"] - p_atm) / 1000.0,
            "PC130.SV": (u.sv_p - p_atm) / 1000.0,
            "PC130.MV": x[:, S.OUTP] * 100.0,
            "FI101.PV": meas["FI101.PV"] * 60.0,
            "LC130.PV": meas["LC130.PV"] * 100.0,
            "LC130.SV": u.sv_l * 100.0,
            "LC130.MV": x[:, S.OUTL] * 100.0,
            "FI130.PV": meas["FI130.PV"] * 60.0,
            "TI130.PV": meas["TI130.PV"].copy(),
            "HV130.MV": u.hv * 100.0,
            "V130.P": (x[:, S.P] - p_atm) / 1000.0,
            "FEED.C2H4.P": np.broadcast_to((hooks.p_supply - p_atm) / 1000.0, (n,)).copy(),
            "PCV101.POS": x[:, S.UP] * 100.0,
            "LCV130.POS": x[:, S.UL] * 100.0,
            "V130.STEAM": np.broadcast_to(m.q_max * u.hv * hooks.steam / 1000.0, (n,)).copy(),
        }
        if tags is None:
            return out
        wanted = list(tags)
        unknown = [t for t in wanted if t not in out]
        if unknown:
            raise KeyError(f"unknown tags {unknown}; valid tags: {', '.join(out)}")
        return {t: out[t] for t in wanted}
