"""The explorer's page: one Bokeh document per browser tab.

Every control change asks for an update; updates are coalesced (a burst of slider
events becomes one evaluation of the latest values) and computed on the server's
loop (`evaluate`, ~10 ms), then pushed as new data sources and HTML blocks. A
``stamp`` data source (a root of its own), written last, carries the sequence
number and the values shown, so a browser test can tell when the page shows a
given design.
"""

from __future__ import annotations

import dataclasses
import html
import json
import math
import uuid
from functools import partial

import numpy as np

from skidder import analytic
from skidder.analytic import SkidderError
from ._design import (BAND_HZ, KMH, PARAM_CONTROLS, TENSILE_WARN, TERRAIN_CHOICES,
                      Design, ExplorerError, engine_scenario, evaluate, export_toml, pareto_point,
                      parse_value, response_grid)
from ._engine import EngineJob
from ._seat import (SEAT_CHOICES, SEAT_CONTROLS, engine_end_stops_html, seat_html, seat_values,
                    seated_params)

CHANNEL_LABELS = {"z": ("floor under the seat, vertical z", "m/s²", "(m/s²)²/Hz"),
                  "theta": ("pitch θ", "rad/s²", "(rad/s²)²/Hz"),
                  "phi": ("roll φ", "rad/s²", "(rad/s²)²/Hz")}
CH = ("z", "theta", "phi")
TIRES = ("front right", "front left", "rear right", "rear left")
COLOURS = {"cur": "#1f5fbf", "ref": "#9a9a9a", "bonded": "#2a9d3a", "contact": "#d2462b",
           "welch": "#1f5fbf"}


def _fmt(v: float) -> str:
    return f"{v:.6g}"


def _pct(new: float, old: float) -> str:
    if old == 0:
        return "–"
    d = (new / old - 1) * 100
    return f"{d:+.1f} %"


def _plot_index(freq_hz, n: int = 1200) -> np.ndarray:
    """Indices of a grid closest to n log-spaced frequencies (unique, sorted)."""
    target = np.geomspace(freq_hz[0], freq_hz[-1], n)
    return np.unique(np.clip(np.searchsorted(freq_hz, target), 0, freq_hz.size - 1))


# y axes: fitted by the server (not DataRange1d, which the browser recomputes, and sends
# back, on every change, and which makes every move repaint everything): padding
# in decades, and the slack a range keeps before it is fitted again
Y_PAD_DEC = (0.5, 0.2)          # below the low end, above the peak
Y_SLACK_DEC = 1.5               # refit when the data leave the range or leave this much unused


def log_range(columns, current=None):
    """(start, end) for a log axis showing ``columns``, or None to keep ``current``.

    The low end is the 0.5th percentile of the positive values (the deepest points of
    a PSD's antiresonance notches may leave the axis), the high end the largest
    value; ``current`` is kept while the data stay inside it with no more than
    Y_SLACK_DEC decades unused on either side, so small changes do not move the axis.
    """
    vals = [np.asarray(c, dtype=float) for c in columns]
    vals = np.concatenate([v[np.isfinite(v) & (v > 0)] for v in vals]) if vals else np.zeros(0)
    if vals.size == 0:
        return None
    lv = np.log10(vals)
    lo, hi = float(np.percentile(lv, 0.5)), float(lv.max())
    if current is not None and all(c is not None and c > 0 for c in current):
        s, e = math.log10(current[0]), math.log10(current[1])
        if s <= lo and hi <= e and lo - s <= Y_SLACK_DEC and e - hi <= Y_SLACK_DEC:
            return None
    return 10 ** (lo - Y_PAD_DEC[0]), 10 ** (hi + Y_PAD_DEC[1])


def _alone(div):
    """``div`` (fixed width and height) in a Pane of its size.

    A Div whose text changes makes BokehJS lay out its parent layout and so, upward,
    the whole page (~16 ms here on every move for the numbers); a Pane is not a
    layout, so the Div inside it lays out itself only (~3 ms).
    """
    from bokeh.models import Pane
    return Pane(elements=[div], styles={"width": f"{div.width}px", "height": f"{div.height}px"})


class ExplorerPage:
    """The widgets, figures and callbacks of one session (see `ExplorerApp.make_document`)."""

    def __init__(self, doc, app):
        from bokeh.events import Reset
        from bokeh.layouts import column, row
        from bokeh.models import (Button, ColumnDataSource, CustomJS, Div, Legend, LegendItem,
                                  NumericInput, PreText, RadioButtonGroup, Range1d, Select, Slider,
                                  TextInput)
        from bokeh.plotting import figure

        self.doc, self.app = doc, app
        self.loaded = app.params
        self.values = self._loaded_values()
        self.terrain = app.initial_terrain
        self.vehicle = "13dof"
        self.track_model = "paper-mean"
        self.seed = 0
        self._seq = 0
        self._pending = False
        self._syncing = False
        self._ref_key = None
        self._ref = None
        self._auto_y = {c: True for c in CH}     # False once the user zooms or pans a figure
        self._y_set = {c: (None, None) for c in CH}     # the y range the server set last
        self.job: EngineJob | None = None
        self.job_id: str | None = None
        self.seat_choice = self._loaded_seat()

        # ---- controls
        self.sliders, self.texts = {}, {}
        rows = {"suspension": [], "tires": [], "conditions": [], "seat": []}
        for name, ctl in {**app.controls, **SEAT_CONTROLS}.items():
            v = self.values[name]
            s = Slider(start=ctl.lo, end=ctl.hi, value=v, step=ctl.step, name=name,
                       title=f"{ctl.label} ({ctl.unit})", width=250, show_value=False,
                       css_classes=[f"sk-{name}"])
            t = TextInput(value=_fmt(v), name=f"{name}_text", width=105,
                          css_classes=[f"sk-{name}-text"])
            s.on_change("value", partial(self._on_slider, name))
            t.on_change("value", partial(self._on_text, name))
            self.sliders[name], self.texts[name] = s, t
            rows[ctl.group].append(row(s, t))
        self.seat_select = Select(title="operator's seat", options=list(SEAT_CHOICES),
                                  value=self.seat_choice, name="seat", width=160)
        self.seat_select.on_change("value", self._on_seat)
        # a terrain file given at the start is a choice of its own (its measured spectra)
        self._file_terrain = getattr(app.initial_terrain, "path", None) and app.initial_terrain
        choices = list(TERRAIN_CHOICES) + ([self._file_terrain.name] if self._file_terrain else [])
        self.terrain_select = Select(title="terrain", options=choices,
                                     value=self.terrain.name if self.terrain.name in choices
                                     else "custom", name="terrain", width=160)
        self.terrain_select.on_change("value", self._on_terrain)
        self.vehicle_group = RadioButtonGroup(labels=["13-DOF suspended", "3-DOF unsuspended"],
                                              active=0, name="vehicle")
        self.vehicle_group.on_change("active", self._on_vehicle)
        self.track_select = Select(title="track model", options=list(analytic.TRACK_MODELS),
                                   value=self.track_model, name="track_model", width=130)
        self.track_select.on_change("value", self._on_track)
        self.seed_input = NumericInput(title="cross-slope seed", value=0, mode="int", low=0,
                                       name="seed", width=110)
        self.seed_input.on_change("value", self._on_seed)
        self.reset_button = Button(label=f"Reset to {self.loaded.name}", name="reset", width=200)
        self.reset_button.on_click(self._reset)
        self.export_text = PreText(text="", name="export", width=330, height=150,
                                   styles={"overflow": "auto"})
        self.export_button = Button(label="Export TOML", name="export_button", width=200,
                                    button_type="primary")
        # the server writes the text on a click (not on every move: each text change
        # re-lays the page out); the browser then saves it
        self.export_button.on_click(self._export)
        self.export_text.js_on_change("text", CustomJS(code="""
            if (!cb_obj.text) return;
            const blob = new Blob([cb_obj.text], {type: "application/toml"});
            const a = document.createElement("a");
            a.href = URL.createObjectURL(blob); a.download = "explored.toml";
            document.body.appendChild(a); a.click(); a.remove();"""))
        self.status = Div(text="", name="status", width=420, height=40)
        # not a Div: a data source changes without a layout pass
        self.stamp = ColumnDataSource(dict(json=[""]), name="stamp")

        # ---- spectra
        self.cur = ColumnDataSource(self._empty(("f",) + CH), name="cur")
        self.ref = ColumnDataSource(self._empty(("f",) + CH), name="ref")
        self.eng = ColumnDataSource(self._empty(("f",) + tuple(
            f"{m}_{c}" for m in ("bonded", "contact", "welch") for c in CH)), name="eng")
        self.figs = []
        grid = response_grid()
        x_range = Range1d(float(grid[0]), float(grid[-1]))      # the model's grid, fixed
        # a legend sample needs one (invisible) point; the legend's items name these
        # stand-ins, not the plotted lines: a legend rebuilds its DOM whenever anything
        # its items reach changes, and the current spectra change on every move
        sample = ColumnDataSource(dict(x=[np.nan], y=[np.nan]))
        for c in CH:
            label, unit, punit = CHANNEL_LABELS[c]
            f = figure(height=230, width=600, x_axis_type="log", y_axis_type="log",
                       x_range=x_range, y_range=Range1d(1e-6, 1e1),
                       title=f"{label} acceleration PSD, {punit}", x_axis_label="frequency (Hz)",
                       tools="pan,wheel_zoom,box_zoom,reset,save", name=f"fig_{c}")
            lines = (
                (f"loaded ({self.loaded.name})", "ref", dict(y=c, source=self.ref, color=COLOURS["ref"],
                                                             line_width=2)),
                # on the overlay layer: a move repaints that canvas only, not the axes,
                # grid, legend and the other lines (the primary layer)
                ("current", "cur", dict(y=c, source=self.cur, color=COLOURS["cur"], line_width=2,
                                        level="overlay")),
                ("current, as Welch sees it", "welch", dict(y=f"welch_{c}", source=self.eng,
                                                            color=COLOURS["welch"], line_dash="dashed")),
                ("engine, bonded", "bonded", dict(y=f"bonded_{c}", source=self.eng,
                                                  color=COLOURS["bonded"])),
                ("engine, contact", "contact", dict(y=f"contact_{c}", source=self.eng,
                                                    color=COLOURS["contact"])))
            items = []
            for text, key, kw in lines:
                name = f"psd_{key}_{c}"
                f.line(x="f", name=name, **kw)
                style = {k: v for k, v in kw.items() if k in ("color", "line_width", "line_dash")}
                stand_in = f.line(x="x", y="y", source=sample, **style)
                # "hide" acts on the stand-in; it passes the state on by name (a
                # reference to the line would make the legend reach its data)
                stand_in.js_on_change("visible", CustomJS(
                    code=f"cb_obj.document.get_model_by_name({json.dumps(name)}).visible = cb_obj.visible"))
                items.append(LegendItem(label=text, renderers=[stand_in]))
            f.add_layout(Legend(items=items, click_policy="hide", label_text_font_size="8pt"), "right")
            f.y_range.on_change("start", partial(self._on_y_range, c))
            f.y_range.on_change("end", partial(self._on_y_range, c))
            f.on_event(Reset, partial(self._on_reset_view, c))
            self.figs.append(f)

        # ---- the seat: the interface's PSD beside the floor's under it
        self.seat_src = ColumnDataSource(self._empty(("f", "floor", "interface")), name="seat_psd")
        self.seat_fig = figure(height=230, width=600, x_axis_type="log", y_axis_type="log",
                               x_range=x_range, y_range=Range1d(1e-4, 1e1), name="fig_seat",
                               title="seat: floor under it and seat-occupant interface, vertical "
                               "acceleration PSD, (m/s²)²/Hz", x_axis_label="frequency (Hz)",
                               tools="pan,wheel_zoom,box_zoom,reset,save")
        self.seat_fig.line(x="f", y="floor", source=self.seat_src, color=COLOURS["ref"],
                           line_width=2, legend_label="floor (acc. 4)", name="seat_floor")
        self.seat_fig.line(x="f", y="interface", source=self.seat_src, color=COLOURS["cur"],
                           line_width=2, legend_label="interface", name="seat_interface")
        self.seat_fig.legend.label_text_font_size = "8pt"
        self.seat_fig.legend.location = "bottom_left"
        self._seat_visible()

        # ---- numbers
        # one Div for every number, of fixed size, in a Pane (see _alone)
        self.numbers = Div(text="", name="numbers", width=560, height=700,
                           styles={"overflow-y": "auto"})

        # ---- Pareto front
        self.pareto_figs = []
        if app.pareto is not None:
            pf = app.pareto
            front = ColumnDataSource(dict(z=pf.front[:, 0], theta=pf.front[:, 1], phi=pf.front[:, 2]))
            marks = ColumnDataSource(dict(z=[pf.nominal[0], pf.optimum[0]],
                                          theta=[pf.nominal[1], pf.optimum[1]],
                                          phi=[pf.nominal[2], pf.optimum[2]],
                                          label=["nominal", "Eq. (20) optimum"]))
            self.pareto_cur = ColumnDataSource(dict(z=[np.nan], theta=[np.nan], phi=[np.nan]),
                                               name="pareto_current")
            for other in ("theta", "phi"):
                f = figure(height=250, width=260, title=f"Pareto front ({pf.objective}): z vs {other}",
                           x_axis_label="z (m/s²)", y_axis_label=f"{other} (rad/s²)",
                           tools="pan,wheel_zoom,reset", name=f"pareto_{other}")
                f.scatter("z", other, source=front, size=5, color="#777777", alpha=0.7)
                f.scatter("z", other, source=marks, size=9, marker="square", color="#444444")
                f.scatter("z", other, source=self.pareto_cur, size=16, marker="star",
                          color=COLOURS["cur"])
                self.pareto_figs.append(f)

        # ---- engine check
        self.engine_button = Button(label="Check on the engine", name="engine_run", width=200,
                                    button_type="success")
        self.engine_button.on_click(self._engine_start)
        self.cancel_button = Button(label="Cancel", name="engine_cancel", width=100, disabled=True)
        self.cancel_button.on_click(self._engine_cancel)
        self.engine_div = Div(text=f"<i>{app.engine_duration_s:g} s MuJoCo rollout of the current "
                              "design, bonded and one-sided contact, in the background.</i>",
                              name="engine", width=520)

        head = Div(text="<h2 style='margin:4px 0'>skidder explore</h2><div>the linear ride model "
                   f"live: parameters <b>{html.escape(self.loaded.name)}</b> "
                   f"(<code>{html.escape(self.loaded.source)}</code>); band {BAND_HZ[0]:g}–"
                   f"{BAND_HZ[1]:g} Hz; 127.0.0.1 only</div>", width=1000)
        left = column(
            Div(text="<b>Suspension</b> (per link)"), *rows["suspension"],
            Div(text="<b>Tires</b> (each)"), *rows["tires"],
            Div(text="<b>Seat</b> (on the cab floor at the seat point)"), self.seat_select,
            *rows["seat"],
            Div(text="<b>Conditions</b>"), row(self.terrain_select, self.track_select, self.seed_input),
            *rows["conditions"], self.vehicle_group, row(self.reset_button, self.export_button),
            _alone(self.status), self.export_text)
        right = column(row(column(*self.figs, self.seat_fig), column(
            _alone(self.numbers), row(self.engine_button, self.cancel_button), self.engine_div,
            *([row(*self.pareto_figs)] if self.pareto_figs else []))))
        doc.add_root(column(head, row(left, right)))
        doc.add_root(self.stamp)
        doc.title = f"skidder explore: {self.loaded.name}"
        doc.on_session_destroyed(self._destroyed)
        self._update()

    # ------------------------------------------------------------------ state
    def _loaded_values(self) -> dict:
        p = self.loaded
        v = {n: getattr(p, n) for n in PARAM_CONTROLS}
        t = self.app.initial_terrain
        v.update(speed_kmh=self.app.initial_speed_mps / KMH, log10_alpha=math.log10(t.alpha),
                 beta=t.beta, exposure_h=self.app.exposure_h)
        v.update(seat_values(p.seat))
        return v

    def _loaded_seat(self) -> str:
        s = self.loaded.seat
        return s.name if s is not None and s.name in SEAT_CHOICES else "none"

    def _ctl(self, name):
        return self.app.controls[name] if name in self.app.controls else SEAT_CONTROLS[name]

    @staticmethod
    def _empty(cols):
        return {c: np.zeros(0, dtype=np.float32) for c in cols}

    def design(self, params=None) -> Design:
        v = self.values
        p = params if params is not None else self.loaded.replace(
            **{n: v[n] for n in PARAM_CONTROLS if v[n] != getattr(self.loaded, n)})
        base = self.loaded.seat if (self.loaded.seat is not None
                                    and self.loaded.seat.name == self.seat_choice) else None
        p = seated_params(p, self.seat_choice, {n: v[n] for n in SEAT_CONTROLS}, base=base)
        return Design(p, vehicle=self.vehicle, terrain=self.terrain,
                      speed_mps=v["speed_kmh"] * KMH, track_model=self.track_model,
                      seed=self.seed, exposure_h=v["exposure_h"])

    def _message(self, text: str, *, error: bool = False):
        colour = "#b00020" if error else "#333333"
        self.status.text = (f"<span style='color:{colour}' data-status='{'error' if error else 'ok'}'>"
                            f"{html.escape(text)}</span>")

    # ------------------------------------------------------------------ callbacks
    def _on_slider(self, name, attr, old, new):
        if self._syncing:
            return
        self._set_value(name, float(new), from_slider=True)

    def _on_text(self, name, attr, old, new):
        if self._syncing:
            return
        try:
            value = parse_value(self._ctl(name), new)
        except ExplorerError as exc:
            self._message(f"refused: {exc}", error=True)
            self._sync(lambda: setattr(self.texts[name], "value", _fmt(self.values[name])))
            return
        self._set_value(name, value, from_slider=False)
        self._message(f"{self._ctl(name).label} = {value:g} {self._ctl(name).unit}")

    def _sync(self, fn):
        self._syncing = True
        try:
            fn()
        finally:
            self._syncing = False

    def _set_value(self, name, value, *, from_slider):
        self.values[name] = value

        def show():
            if from_slider:
                self.texts[name].value = _fmt(value)
            else:
                self.sliders[name].value = value
            if name in ("log10_alpha", "beta"):
                self.terrain_select.value = "custom"
        self._sync(show)
        if name in ("log10_alpha", "beta"):
            self.terrain = analytic.TerrainPSD(10 ** self.values["log10_alpha"], self.values["beta"])
        self.request_update()

    def _on_terrain(self, attr, old, new):
        if self._syncing or new == "custom":
            if new == "custom" and not self._syncing:
                self.terrain = analytic.TerrainPSD(10 ** self.values["log10_alpha"], self.values["beta"])
                self.request_update()
            return
        if self._file_terrain and new == self._file_terrain.name:
            self.terrain = self._file_terrain
        else:
            self.terrain = analytic.terrain(new)
        self.values["log10_alpha"] = math.log10(self.terrain.alpha)
        self.values["beta"] = self.terrain.beta

        def show():
            for n in ("log10_alpha", "beta"):
                c = self.app.controls[n]
                self.sliders[n].value = min(max(self.values[n], c.lo), c.hi)
                self.texts[n].value = _fmt(self.values[n])
        self._sync(show)
        self.request_update()

    def _on_seat(self, attr, old, new):
        if self._syncing:
            return
        self.seat_choice = new
        if new != "none":
            self.values.update(seat_values(analytic.load_seat(new)))

        def show():
            for n in SEAT_CONTROLS:
                self.sliders[n].value = self.values[n]
                self.texts[n].value = _fmt(self.values[n])
        self._sync(show)
        self._seat_visible()
        self.request_update()

    def _seat_visible(self):
        on = self.seat_choice != "none"
        self.seat_fig.visible = on
        for n in SEAT_CONTROLS:
            self.sliders[n].visible = self.texts[n].visible = on

    def _on_vehicle(self, attr, old, new):
        self.vehicle = "13dof" if new == 0 else "3dof"
        for n in PARAM_CONTROLS:
            if self.app.controls[n].group == "suspension":
                self.sliders[n].disabled = self.texts[n].disabled = self.vehicle == "3dof"
        if self.vehicle == "3dof":
            self._message("3-DOF: the same vehicle with the suspension welded (its rigid "
                          "equivalent); only the tires act")
        self.request_update()

    def _on_track(self, attr, old, new):
        self.track_model = new
        self.request_update()

    def _on_seed(self, attr, old, new):
        if new is None or int(new) < 0:
            self._message(f"refused: cross-slope seed: {new!r} must be an integer >= 0", error=True)
            self._sync(lambda: setattr(self.seed_input, "value", self.seed))
            return
        self.seed = int(new)
        self.request_update()

    def _reset(self):
        self.values = self._loaded_values()
        self.terrain = self.app.initial_terrain
        self.track_model, self.seed = "paper-mean", 0
        self.seat_choice = self._loaded_seat()

        def show():
            self.seat_select.value = self.seat_choice
            for n, s in self.sliders.items():
                s.value = self.values[n]
                self.texts[n].value = _fmt(self.values[n])
            self.terrain_select.value = (self.terrain.name if self.terrain.name
                                         in self.terrain_select.options else "custom")
            self.track_select.value = self.track_model
            self.seed_input.value = 0
            self.vehicle_group.active = 0
        self._sync(show)
        self.vehicle = "13dof"
        for n in PARAM_CONTROLS:
            self.sliders[n].disabled = self.texts[n].disabled = False
        self._seat_visible()
        self._message(f"reset to {self.loaded.name}")
        self.request_update()

    def _on_y_range(self, c, attr, old, new):
        # callbacks of our own changes may run later (under the update's hold): a value
        # other than the one the server set is the user's zoom or pan
        if new != self._y_set[c][0 if attr == "start" else 1]:
            self._auto_y[c] = False

    def _on_reset_view(self, c, event):
        # the reset tool: the axis follows the data again
        self._auto_y[c] = True
        self._fit_y(c, force=True)

    def _fit_y(self, c, *, force=False):
        """Refit figure c's y axis to what it shows, when the data have left it (log_range)."""
        if not self._auto_y[c]:
            return
        f = self.figs[CH.index(c)]
        cols = [self.ref.data.get(c, ()), self.cur.data.get(c, ())]
        fe = np.asarray(self.eng.data.get("f", ()), dtype=float)
        shown = (fe >= f.x_range.start) & (fe <= f.x_range.end)     # the engine's Welch bins
        cols += [np.asarray(self.eng.data[k])[shown] for k in
                 (f"{m}_{c}" for m in ("welch", "bonded", "contact")) if len(self.eng.data[k]) == fe.size]
        r = log_range(cols, None if force else (f.y_range.start, f.y_range.end))
        if r is None:
            return
        self._y_set[c] = r
        f.y_range.update(start=r[0], end=r[1])

    # ------------------------------------------------------------------ update
    def request_update(self):
        """Coalesce: one evaluation of the latest values after the queued events."""
        if not self._pending:
            self._pending = True
            self.doc.add_next_tick_callback(self._update)

    def _update(self):
        self._pending = False
        try:
            design = self.design()
            ev = evaluate(design)
        except SkidderError as exc:       # ParameterError, TerrainError, ExplorerError
            self._message(f"refused: {exc}", error=True)
            return
        # held, the update's changes go out together after _show; repeated changes of
        # one property are merged, but Bokeh still sends one PATCH-DOC per change
        # (measured: spectra, numbers and stamp are three messages), in the order made
        self.doc.hold("combine")
        try:
            self._show(design, ev)
        finally:
            self.doc.unhold()

    def _show(self, design, ev):
        key = dataclasses.replace(design, params=self.loaded)
        if key != self._ref_key:
            self._ref_key, self._ref = key, evaluate(key)
            self.ref.data = self._psd_data(self._ref)
        ref = self._ref
        self.cur.data = self._psd_data(ev)
        for c in CH:
            self._fit_y(c, force=self._seq == 0)     # the first fit replaces the placeholder
        pareto = self._pareto(design) if self.app.pareto is not None else ""
        if ev.seat is not None:
            idx = _plot_index(ev.freq_hz)
            self.seat_src.data = {"f": ev.freq_hz[idx].astype(np.float32),
                                  "floor": ev.seat["psd"][idx, 0].astype(np.float32),
                                  "interface": ev.seat["psd"][idx, 1].astype(np.float32)}
            r = log_range([self.seat_src.data["floor"], self.seat_src.data["interface"]],
                          (self.seat_fig.y_range.start, self.seat_fig.y_range.end))
            if r is not None:
                self.seat_fig.y_range.update(start=r[0], end=r[1])
        self.numbers.text = (self._rms_html(ev, ref) + seat_html(ev.seat) + self._validity_html(ev)
                             + pareto + self._modes_html(ev))
        self._seq += 1
        shown = {n: self.values[n] for n in self.values}
        self.stamp.data = dict(json=[json.dumps({
            "seq": self._seq, "values": shown, "vehicle": self.vehicle,
            "terrain": self.terrain.name, "track_model": self.track_model,
            "seat": self.seat_choice})])

    def _export(self):
        text = self.export(self.design())
        # a changed text is what makes the browser save it: mark repeats
        self.export_text.text = text if text != self.export_text.text else text + "\n"
        self._message("exported the current design as explored.toml (a parameter set for --params)")

    def export(self, design: Design) -> str:
        cond = (f"{design.vehicle}, {design.speed_mps / KMH:g} km/h, terrain {design.terrain.name}\n"
                f"#   (alpha {design.terrain.alpha:.4g}, beta {design.terrain.beta:.4g}), "
                f"{design.track_model}, seed {design.seed}")
        return export_toml(self.loaded, design.params, base=self.app.base, conditions=cond)

    @staticmethod
    def _psd_data(ev):
        # display only (the rms use every bin): about two points per pixel on the
        # log axis instead of 2991, which halves the repaint
        idx = _plot_index(ev.freq_hz)
        d = {"f": ev.freq_hz[idx].astype(np.float32)}
        for j, c in enumerate(CH):
            d[c] = ev.psd[idx, j].astype(np.float32)
        return d

    @staticmethod
    def _rms_html(ev, ref) -> str:
        rows = []
        for kind in ("unweighted", "weighted"):
            cells = []
            for c in CH:
                v, r = ev.rms[kind][c], ref.rms[kind][c]
                cells.append(f"<td data-rms='{kind}-{c}' style='text-align:right'>{v:.3f}</td>"
                             f"<td data-change='{kind}-{c}' style='color:#666'>{_pct(v, r)}</td>")
            rows.append(f"<tr><th style='text-align:left'>{kind}</th>{''.join(cells)}</tr>")
        head = "".join(f"<th colspan=2>{CHANNEL_LABELS[c][0]} ({CHANNEL_LABELS[c][1]})</th>" for c in CH)
        expo = []
        for key, label in (("a_v", "a_v (health, seat x y z)"), ("a8_eq19", "A(8) Eq. (19)"),
                           ("a8_eu", "A(8) EU 2002/44/EC")):
            v, r = getattr(ev, key), getattr(ref, key)
            expo.append(f"<tr><th style='text-align:left'>{label}</th><td data-expo='{key}' "
                        f"style='text-align:right'>{v:.3f}</td><td style='color:#666'>"
                        f"{_pct(v, r)}</td><td>m/s²</td></tr>")
        cls_change = "" if ev.eu_class == ref.eu_class else f" (loaded: {ref.eu_class})"
        return (f"<table style='font-size:10pt;border-collapse:collapse' cellpadding=3>"
                f"<tr><th>Table 4 rms (z: cab floor under the seat), {BAND_HZ[0]:g}–{BAND_HZ[1]:g} Hz</th>{head}</tr>"
                f"{''.join(rows)}</table>"
                f"<div style='font-size:9pt;color:#666'>weighted: ISO 2631-1 Wk (z), We (θ, φ); "
                f"change against the loaded design under the same conditions</div>"
                f"<table style='font-size:10pt' cellpadding=2>{''.join(expo)}</table>"
                f"<div style='font-size:10pt'>daily exposure {ev.exposure_h:g} h; EU class "
                f"<b data-expo='eu_class'>{html.escape(ev.eu_class)}</b>{html.escape(cls_change)} "
                f"(action 0.5, limit 1.15 m/s² A(8))</div>")

    @staticmethod
    def _validity_html(ev) -> str:
        worst = float(np.max(ev.tensile))
        parts = ", ".join(f"{t} {v:.1%}" for t, v in zip(TIRES, ev.tensile))
        text = (f"<div data-tensile='{worst:.6f}' style='font-size:10pt'>linear tire forces "
                f"tensile (fraction of time): {parts}</div>")
        if worst > TENSILE_WARN:
            text += (f"<div data-warning='tensile' style='color:#b00020;font-size:10pt'>⚠ above "
                     f"{TENSILE_WARN:.0%}: the linear model assumes bonded tires; here they would "
                     f"pull up to {worst:.1%} of the time, so it is outside its validity "
                     "(a lower bound on lift-off). Check on the engine (contact).</div>")
        return text

    @staticmethod
    def _modes_html(ev) -> str:
        rows = []
        for i, m in enumerate(ev.modes, 1):
            z = "overdamped" if m.overdamped else f"{m.damping_ratio:.3f}"
            rows.append(f"<tr><td>{i}</td><td style='text-align:right'>{m.freq_hz:.3f}</td>"
                        f"<td style='text-align:right'>{z}</td><td>{html.escape(m.dominant)} "
                        f"({float(np.max(m.energy)):.0%})</td></tr>")
        return ("<b>Modes</b><table style='font-size:9pt' cellpadding=2><tr><th>#</th>"
                "<th>f (Hz)</th><th>ζ</th><th>dominant (energy share)</th></tr>"
                + "".join(rows) + "</table>")

    def _pareto(self, design: Design):
        pf = self.app.pareto
        if design.vehicle != "13dof":
            self.pareto_cur.data = dict(z=[np.nan], theta=[np.nan], phi=[np.nan])
            return "<div><i>the Pareto front is of the 13-DOF vehicle</i></div>"
        pt = pareto_point(pf, design.params)
        self.pareto_cur.data = dict(z=[pt[0]], theta=[pt[1]], phi=[pt[2]])
        d = np.abs(pf.front / pt - 1).max(axis=1) if len(pf.front) else np.array([np.inf])
        dominated = bool(np.any(np.all(pf.front <= pt, axis=1) & np.any(pf.front < pt, axis=1)))
        return (
            f"<div style='font-size:10pt'>current design on the front's terms ({pf.objective} rms, "
            f"{html.escape(pf.terrain.name)}, {pf.speed_mps / KMH:g} km/h, {pf.track_model}): "
            f"<span data-pareto='point'>z {pt[0]:.3f}, θ {pt[1]:.3f}, φ {pt[2]:.3f}</span>; "
            f"{'dominated by a front design' if dominated else 'not dominated by the front'}; "
            f"nearest front design within {float(d.min()):.1%}</div>")

    # ------------------------------------------------------------------ engine
    def _engine_start(self):
        if self.job is not None and not self.job.state.finished:
            return
        scenario = engine_scenario(self.design(), self.app.engine_duration_s)
        self.job_id = uuid.uuid4().hex[:12]
        self.eng.data = self._empty(tuple(self.eng.data))
        self.engine_button.disabled, self.cancel_button.disabled = True, False
        self.engine_div.text = self._progress_html("starting", 0.0)
        self.job = self.app.start_job(self.job_id, scenario,
                                      lambda st: self.doc.add_next_tick_callback(
                                          partial(self._engine_state, st)))

    def _engine_cancel(self):
        if self.job is not None:
            self.job.cancel()

    @staticmethod
    def _progress_html(phase, frac):
        return (f"<div data-engine='{phase}'>engine: {html.escape(phase)} <progress value='{frac:.3f}' "
                f"max='1' style='width:260px'></progress> {frac:.0%}</div>")

    def _engine_state(self, st):
        if not st.finished:
            self.engine_div.text = self._progress_html(st.phase, st.fraction)
            return
        self.engine_button.disabled, self.cancel_button.disabled = False, True
        if st.phase == "cancelled":
            self.engine_div.text = "<div data-engine='cancelled'>engine check cancelled; its process has ended</div>"
            return
        if st.phase == "failed":
            self.engine_div.text = (f"<div data-engine='failed' style='color:#b00020'>engine check "
                                    f"failed: {html.escape(str(st.error))}</div>")
            return
        res = st.result
        data = self._empty(tuple(self.eng.data))
        rows = []
        for c in CH:
            d = res["channels"].get(c, {})
            if "freq_hz" in d:
                data["f"] = np.asarray(d["freq_hz"], dtype=np.float32)
                data[f"welch_{c}"] = np.asarray(d["psd_analytic_welch"], dtype=np.float32)
            for m in ("bonded", "contact"):
                if f"psd_{m}" in d:
                    data[f"{m}_{c}"] = np.asarray(d[f"psd_{m}"], dtype=np.float32)
            cells = [f"{d['rms_analytic_welch']:.3f}" if d else "–"]
            for m in ("bonded", "contact"):
                cells.append(f"{d[f'rms_{m}']:.3f} (×{d[f'rms_{m}'] / d['rms_analytic_welch']:.2f}, "
                             f"{d[f'in_band_{m}']:.0%} in band)" if f"rms_{m}" in d else "–")
            rows.append(f"<tr><th>{CHANNEL_LABELS[c][0]}</th><td data-engine-rms='analytic-{c}'>"
                        f"{cells[0]}</td><td data-engine-rms='bonded-{c}'>{cells[1]}</td>"
                        f"<td data-engine-rms='contact-{c}'>{cells[2]}</td></tr>")
        n = len(data["f"])
        for k in data:
            if len(data[k]) != n:
                data[k] = np.full(n, np.nan, dtype=np.float32)
        self.eng.data = data
        for c in CH:
            self._fit_y(c)
        errs = "".join(f"<div style='color:#b00020'>{html.escape(m)}: {html.escape(e)}</div>"
                       for m, e in res.get("errors", {}).items())
        loss = res.get("contact_loss_fraction")
        loss_txt = ("<div>contact run, tire off the ground: " + ", ".join(
            f"{t} {v:.1%}" for t, v in zip(TIRES, loss)) + "</div>") if loss else ""
        link = (f"<div><a href='/engine/{self.job_id}/playback.html' target='_blank' "
                f"data-engine='playback'>3-D playback of the {res['playback']} run</a></div>"
                if res.get("playback") else "")
        self.engine_div.text = (
            f"<div data-engine='done' style='font-size:10pt'><b>engine check</b>, {res['duration_s']:g} s "
            f"analysed, seed {res['seed']} (band rms, unweighted; analytic as Welch estimates it)"
            f"<table cellpadding=2><tr><th></th><th>analytic</th><th>bonded</th><th>contact</th></tr>"
            f"{''.join(rows)}</table>{loss_txt}{errs}{link}"
            f"{engine_end_stops_html(res, self.seat_choice != 'none')}</div>")

    def _destroyed(self, session_context):
        if self.job is not None:
            self.job.cancel()
