"""qcar from Python: fit, identify and simulate suspension components.

A thin layer over qcar's C++ libraries (the same code as the `qcar` command):
every computation runs in C++ with the GIL released, and what a function
returns equals what the command writes for the same inputs (model files, sim
metrics and sweep rows bit for bit). See README.md, "Python".

    import numpy as np, qcar
    fit = qcar.fit(x_mm, force_n, x_unit="mm", y_unit="N", component="spring")
    print(fit)                              # the summary `qcar fit` prints
    car = qcar.Vehicle("light").replace(spring=fit.model)
    run = qcar.simulate(car, "bump:height=0.05,length=1", t_end=3)
    run["x_s"], run.metrics["metrics"]["sprung_acceleration_wk_rms"]

Errors in what is handed in raise qcar.InputError (a ValueError) with the
command line's message and its `file`, `line` and `field`.
"""
import collections.abc
import json
import os

from . import _qcar

__version__ = _qcar.__version__
InputError = _qcar.InputError
ComponentModel = _qcar.ComponentModel
IdentifySettings = _qcar.IdentifySettings

__all__ = ["InputError", "Table", "read_csv", "Fit", "Interval", "ComponentModel", "load_model", "fit", "identify", "Identification",
           "identify_system", "SystemIdentification", "Vehicle",
           "presets", "simulate", "Simulation", "compare", "Comparison", "SweepSpec", "sweep", "SweepResult",
           "merge_sweep_shards", "read_sweep"]

_SERIES_UNITS = {"t": "s", "road": "m", "x_s": "m", "v_s": "m/s", "a_s": "m/s^2", "x_u": "m", "v_u": "m/s",
                 "a_u": "m/s^2", "susp_travel": "m", "tire_force": "N"}


def _table(columns):
    """A dict of equal-length arrays, as a pandas DataFrame when pandas is there."""
    try:
        import pandas
    except ImportError:
        return columns
    return pandas.DataFrame(columns)


# --- tables ---------------------------------------------------------------------------------------------------


class Table(dict):
    """Columns of a CSV file read by qcar's reader (the one `qcar fit` and
    `qcar identify` use: delimiter detected, '#' comments skipped, units from
    headers such as "deflection [mm]"): a dict of name -> numpy array in the
    file's units; .units maps names to unit symbols ("" when none)."""

    def __init__(self, columns, units):
        super().__init__(columns)
        self.units = units


def read_csv(path, columns=None, *, delimiter=None, decimal_comma=False):
    """Reads the named columns (by header name or 1-based index; None: all) of
    a CSV file. delimiter (",", ";", "|" or "tab"; None: detected) and
    decimal_comma are the command line's --delimiter and --decimal-comma;
    .format says how the file was read ("delimiter ';' (detected), decimal comma")."""
    values, units, csv_format = _qcar.read_csv(os.fspath(path), [str(c) for c in (columns or [])],
                                               delimiter or "", decimal_comma)
    table = Table(values, units)
    table.format = csv_format
    return table


# --- component models --------------------------------------------------------------------------------------


def _evaluate(model, x, unit, output_unit, with_domain):
    import numpy
    scalar = numpy.ndim(x) == 0
    y, inside = model.evaluate(numpy.atleast_1d(numpy.asarray(x, dtype=float)), unit or "", output_unit or "")
    if scalar:
        y, inside = float(y[0]), bool(inside[0])
    return (y, inside) if with_domain else y


def _model_call(self, x, unit=None, output_unit=None, with_domain=False):
    """The polynomial at x (in `unit`, default the model's input unit), in
    `output_unit` (default the model's); with_domain=True also returns, for
    each x, whether it lies in the fitted domain. A version-2 model's effects
    are not evaluated (they need a record's rates and time)."""
    return _evaluate(self, x, unit, output_unit, with_domain)


def _model_attr(key):
    return property(lambda self: self.document[key])


def _intervals(model, x, kind, level, simultaneous, new_weight, unit, output_unit):
    import numpy
    scalar = numpy.ndim(x) == 0
    fitted, low, high, description = model.intervals(numpy.atleast_1d(numpy.asarray(x, dtype=float)), kind, level,
                                                      simultaneous, new_weight, unit or "", output_unit or "")
    if scalar:
        fitted, low, high = float(fitted[0]), float(low[0]), float(high[0])
    return Interval(fitted, low, high, description)


Interval = collections.namedtuple("Interval", ["fitted", "low", "high", "description"])
Interval.__doc__ = """What prediction_interval and confidence_band return: the fitted value,
the lower and upper bound (arrays, or floats for a scalar x, in the output
unit asked for) and the words `qcar eval --interval` prints for them
("95 % pointwise prediction interval of a new observation of weight 1
(t(297) = 1.968), least squares"): the bound and the fit it comes from."""


def _prediction_interval(self, x, level=0.95, *, simultaneous=False, new_weight=1.0, unit=None, output_unit=None):
    """The interval a new observation at x falls in with probability `level`
    (fit/bands.h; `qcar eval --interval prediction`): pointwise Student t, or
    with simultaneous=True Scheffe's bound, which holds at every x at once.
    new_weight is the new observation's weight (w = 1/sigma^2 in the units
    the fit's weights were given in; 1 for an unweighted fit). Returns an
    Interval(fitted, low, high, description)."""
    return _intervals(self, x, "prediction", level, simultaneous, new_weight, unit, output_unit)


def _confidence_band(self, x, level=0.95, *, simultaneous=False, unit=None, output_unit=None):
    """The band the fitted curve itself lies in with probability `level`
    (`qcar eval --interval confidence`; simultaneous=True: Working-Hotelling).
    Returns an Interval(fitted, low, high, description)."""
    return _intervals(self, x, "confidence", level, simultaneous, 1.0, unit, output_unit)


ComponentModel.__call__ = _model_call
ComponentModel.prediction_interval = _prediction_interval
ComponentModel.confidence_band = _confidence_band
ComponentModel.__repr__ = lambda self: (f"<qcar.ComponentModel {self.component} degree {self.degree}, "
                                        f"{self.output['name']} [{self.output['unit']}] vs {self.input['name']} "
                                        f"[{self.input['unit']}], {len(self.effects)} effect(s)>")
for _key in ("component", "input", "output", "degree", "scaling", "domain", "domain_si", "stats", "selection",
             "warnings", "provenance", "version"):
    setattr(ComponentModel, _key, _model_attr(_key))
ComponentModel.uncertainty = property(lambda self: self.document.get("uncertainty"))
ComponentModel.robust = property(lambda self: self.document.get("robust"))
ComponentModel.effects = property(lambda self: self.document.get("effects", []))
ComponentModel.joint = property(lambda self: self.document.get("joint"))  # a version-6 joint law, or None
ComponentModel.coefficients = property(lambda self: _array(self.document["coefficients"]))
ComponentModel.coefficients_si = property(lambda self: _array(self.document["coefficients_si"]))
ComponentModel.to_dict = lambda self: json.loads(self.to_json())
ComponentModel.degrees = property(lambda self: _table(self.degree_table))


_native_save = ComponentModel.save
ComponentModel.save = lambda self, path, force=False: _native_save(self, os.fspath(path), force)
_native_load = ComponentModel.load


def load_model(path):
    """Reads a component model file (qcar fit --json, qcar identify --model-out), strictly."""
    return _native_load(os.fspath(path))


def _array(values):
    import numpy
    return numpy.array([numpy.nan if v is None else v for v in values], dtype=float)


# --- fitting -------------------------------------------------------------------------------------------------


class Fit:
    """A fitted polynomial law (what `qcar fit` computes), with its degree study.

    coefficients, stderr, ci95 (rows [low, high]): the chosen degree's, in the
    data's units; the same with _si in SI. statistics: n, dof, sse, sst, r2,
    adj_r2, rmse, error_pct, aic, bic, cond, rank, cv_rmse (errors in the
    output's unit; None where not known, as in the model file). degrees: the
    degree table (a pandas DataFrame when pandas is installed, else a dict of
    arrays). model: the ComponentModel the command would write with --json;
    to_json() is that file's text. prediction_interval(x) and
    confidence_band(x) give the bands of fit/bands.h. Under robust=...:
    robust (the IRLS account, a dict) and robust_weights (one per point).
    """

    def __init__(self, native):
        self._native = native
        self.model = native.model
        u = self.model.coefficient_intervals
        import numpy
        self.coefficients = self.model.coefficients
        self.coefficients_si = self.model.coefficients_si
        self.stderr, self.stderr_si = u["stderr"], u["stderr_si"]
        self.ci95 = numpy.column_stack([u["ci95_low"], u["ci95_high"]])
        self.ci95_si = numpy.column_stack([u["ci95_low_si"], u["ci95_high_si"]])
        self.statistics = {k: v for k, v in self.model.stats.items() if k not in ("stderr", "ci95")}
        self.robust_weights = native.robust_weights

    degree = property(lambda self: self.model.degree)
    domain = property(lambda self: tuple(self.model.domain))
    domain_si = property(lambda self: tuple(self.model.domain_si))
    x_unit = property(lambda self: self.model.input["unit"])
    y_unit = property(lambda self: self.model.output["unit"])
    selection = property(lambda self: self.model.selection)
    warnings = property(lambda self: self.model.warnings)
    degrees = property(lambda self: _table(self.model.degree_table))
    robust = property(lambda self: self.model.robust)

    def __call__(self, x, unit=None, output_unit=None, with_domain=False):
        """The fitted polynomial at x; see ComponentModel.__call__."""
        return _evaluate(self.model, x, unit, output_unit, with_domain)

    def prediction_interval(self, x, level=0.95, *, simultaneous=False, new_weight=1.0, unit=None, output_unit=None):
        return self.model.prediction_interval(x, level, simultaneous=simultaneous, new_weight=new_weight, unit=unit,
                                              output_unit=output_unit)

    def confidence_band(self, x, level=0.95, *, simultaneous=False, unit=None, output_unit=None):
        return self.model.confidence_band(x, level, simultaneous=simultaneous, unit=unit, output_unit=output_unit)

    prediction_interval.__doc__ = _prediction_interval.__doc__
    confidence_band.__doc__ = _confidence_band.__doc__

    def to_json(self):
        """The model file `qcar fit --json` writes, as text."""
        return self.model.to_json()

    def save(self, path, force=False):
        """Writes the model file; see ComponentModel.save."""
        self.model.save(path, force)

    def __repr__(self):
        return self._native.summary

    _repr_pretty_ = lambda self, p, cycle: p.text(repr(self))  # noqa: E731  (IPython)


def fit(x, y, *, w=None, degree=None, min_degree=1, max_degree=10, select="bic", elbow_threshold=1.0,
        x_unit=None, y_unit=None, component="generic", through_origin=False, fixed_intercept=None, cv_folds=5,
        x_name="", y_name="", x_convention="", y_convention="", robust=None, level=0.95, simultaneous=False,
        assume_si=False):
    """Fits least-squares polynomials as `qcar fit` does and returns a Fit.

    x, y (and w, where w multiplies the squared residual, w = 1/sigma^2) are
    1-D arrays in x_unit/y_unit; contiguous float64 arrays are used in place.
    Units are never guessed: an axis without a unit is an InputError naming
    x_unit or y_unit, unless assume_si=True (`qcar fit --assume-si`), which
    reads it in the SI unit of the component's dimension and is recorded in
    the model's provenance (options.assume_si, columns.x_unit_source). degree fixes the degree;
    otherwise min_degree..max_degree are tried and `select` (bic, aic, cv,
    elbow) chooses. component (spring, damper, tire, generic) sets the
    expected dimensions and sign conventions written to the model.
    robust ("bisquare" or "huber") fits each degree by iteratively reweighted
    least squares (`qcar fit --robust`); level and simultaneous set the bands
    the summary prints (`--level`, `--simultaneous`).
    """
    return Fit(_qcar.fit(x, y, w, degree, min_degree, max_degree, select, elbow_threshold, x_unit, y_unit,
                         component, through_origin, fixed_intercept, cv_folds, x_name, y_name, x_convention,
                         y_convention, robust or "", level, simultaneous, assume_si))


# --- identification ------------------------------------------------------------------------------------------

Identification = collections.namedtuple("Identification", ["report", "model", "summary", "residuals"])
Identification.__doc__ = """What qcar.identify returns: report (the dict `qcar identify --report`
writes), model (the final law, a ComponentModel; version 2 when effects were
added), summary (the table `qcar identify` prints) and residuals (a dict of
arrays: t, x, y, baseline, final, residual_before, residual_after, role; role
0 fit, 1 select, 2 test)."""

_DIFFERENTIATOR_SETTINGS = ("central_differences", "sg_window", "sg_order")


def identify(t, x, y, *, aux=None, x_unit=None, y_unit=None, t_unit=None, aux_units=None, component="generic",
             x_name="x", y_name="y", validate=None, assume_si=False, **settings):
    """Finds the effects a polynomial law lacks, as `qcar identify` does.

    t (None: no time column), x, y and aux are 1-D arrays in the units
    given; an array without a unit is an InputError naming its unit
    argument, unless assume_si=True (`qcar identify --assume-si`: SI,
    recorded in the report and model). aux is a dict {role: array} with roles
    "displacement" (a length) and "voltage" (V, a scheduling input: effect
    parameters and polynomial coefficients affine in it, as `--aux
    voltage=COL`), aux_units then a dict {role: unit}; or a list of one
    array, the displacement. A scheduled law's model is version 4 (scheduled
    effects) or 5 (scheduled coefficients).
    validate (`--validate`) is a test record in the same units: a dict with
    x, y, t (when the record has time) and optionally aux; its rows are the
    test rows and the record only fits and selects.
    settings are the command's options with underscores: x_is_position,
    smooth_y, lowpass_hz, lowpass_order, decimate, central_differences,
    trim_edges, sg_window, sg_order, max_rate_error, holdout_blocks,
    split (FIT, SELECT, TEST fractions), gap_factor, min_delta_bic,
    min_improvement, max_effects, screen_samples (`--screen-samples`),
    effects (a list of types),
    schedule_polynomial (False: `--no-polynomial-schedule`), loss,
    loss_scale, min_degree, max_degree, select, lb_lags, lb_level, joint (a
    list of regressor roles: `--joint`, the model is then version 6 when the
    joint law is chosen), joint_max_degree. As on the
    command line, the differentiator is chosen by the bandwidth check unless
    central_differences, sg_window or sg_order is given (or
    auto_differentiator=False). Returns an Identification(report, model,
    summary, residuals).
    """
    s = _qcar.IdentifySettings()
    s.component = component
    if "auto_differentiator" not in settings:
        s.auto_differentiator = not any(settings.get(k) not in (None, False) for k in _DIFFERENTIATOR_SETTINGS)
    for key, value in settings.items():
        if not hasattr(s, key):
            raise InputError(f"'{key}': unknown setting (known: "
                             + ", ".join(k for k in dir(s) if not k.startswith("_")) + ")")
        setattr(s, key, list(value) if key in ("effects", "split", "joint") else value)
    aux_roles = []
    if isinstance(aux, dict):
        aux_roles = list(aux)
        units = aux_units or {}
        if not isinstance(units, dict):
            raise InputError("aux_units: a dict {role: unit} when aux is a dict")
        aux_units = [units.get(role) for role in aux_roles] if units else []
        aux = list(aux.values())
    aux = [] if aux is None else list(aux)
    aux_units = [] if aux_units is None else list(aux_units)
    test_t = test_x = test_y = None
    test_aux = []
    if validate is not None:
        unknown = set(validate) - {"t", "x", "y", "aux"}
        if unknown or "x" not in validate or "y" not in validate:
            raise InputError("validate: a dict with x, y, t (when the record has time) and optionally aux"
                             + (f"; unknown keys {sorted(unknown)}" if unknown else ""))
        test_t, test_x, test_y = validate.get("t"), validate["x"], validate["y"]
        test_aux = validate.get("aux") or []
        test_aux = [test_aux[role] for role in aux_roles] if isinstance(test_aux, dict) else list(test_aux)
    return Identification(*_qcar.identify(t, x, y, aux, x_unit, y_unit, t_unit, aux_units, x_name, y_name, s,
                                          test_t, test_x, test_y, test_aux, aux_roles, assume_si))


# --- system identification (`qcar identify-system`) --------------------------------------------------

SystemIdentification = collections.namedtuple("SystemIdentification", ["report", "model", "summary", "warnings"])

# Arguments whose names differ from the options' (t is --t, measure is --measure).
_SYSTEM_RENAMED = {"t": "t_column", "measure": "measures", "min_improvement": "min_improvement_pct"}


def _is_path(data):
    return isinstance(data, (str, os.PathLike))


def _record_columns(data, name):
    """None for a record file; else the (header, array) pairs of a dict of
    1-D arrays or a DataFrame's columns, handed to C++ as they are."""
    if _is_path(data):
        return None
    if hasattr(data, "columns") and hasattr(data, "__getitem__"):  # a pandas DataFrame
        return [(str(c), data[c].to_numpy()) for c in data.columns]
    if isinstance(data, collections.abc.Mapping):
        return [(str(k), v) for k, v in data.items()]
    raise InputError(f"{name}: expected a record file path, a dict of 1-D arrays or a DataFrame")


def identify_system(data, *, structure="oscillator", measure=None, validate=None, effects=None, model_out=None,
                    force=False, **settings):
    """Identifies a dynamic system from a record, as `qcar identify-system` does.

    data is the record: a file (CSV or .mat), read as the command reads it,
    or in memory, a dict {column: 1-D array} or a pandas DataFrame. Columns in
    memory are named and selected as a file's header cells ("a_s", "x [mm]"),
    with the same COL[:UNIT] specs and unit rules (no unit guessed unless
    assume_si=True), and give the same record as a file of the same numbers;
    contiguous float64 arrays are used without a copy. Messages name them
    "data" (validate records "validate[i]"), the column and a bad value's
    0-based row; the report's input sha256 is then null. The
    other arguments are the command's options with underscores, given as on
    the command line (columns as "COL[:UNIT]", rows as "A:B"):
      oscillator: input, output, t or fs, rows, test_rows (a list),
        init_samples, max_degree, input_hold, initial_state, test_initial (a
        list of NAME=RULE), shooting_samples, mass, lb_lags, lb_level;
      quarter-car: vehicle, spring, damper, tire, road, t, measure (a dict
        {signal: "COL[:UNIT]"} or a list of "SIGNAL=COL[:UNIT]"), validate (a
        record or a list of records, each a file, a dict or a DataFrame, with
        the same columns), fit_masses, no_law_factors, rest_samples,
        test_fraction, max_misfit, max_changes, extrapolate; model_out=DIR
        writes the updated component files and DIR/vehicle.json (as
        --model-out, replacing files only with force=True);
      both: effects (a list of types; [] for none), substeps, holdout_blocks,
        min_delta_bic, min_improvement (percent), delimiter, decimal_comma,
        assume_si.
    Returns a SystemIdentification(report, model, summary, warnings): the
    qcar.system_report document, the oscillator's qcar.system_model document
    (None for the quarter car), the summary the command prints and its
    warnings. The computation runs with the GIL released.
    """
    s = _qcar.IdentifySystemSettings()
    data_columns = _record_columns(data, "data")
    s.data = "data" if data_columns is not None else os.fspath(data)
    s.structure = structure
    if effects is not None:
        s.effects = list(effects) or ["none"]
        s.effects_given = True
    if measure is not None:
        settings["measures"] = [f"{k}={v}" for k, v in measure.items()] if isinstance(measure, dict) else list(measure)
    validate_columns = []
    if validate is not None:
        one = _is_path(validate) or hasattr(validate, "columns") or isinstance(validate, collections.abc.Mapping)
        records = [validate] if one else list(validate)
        validate_columns = [_record_columns(v, f"validate[{i}]") for i, v in enumerate(records)]
        settings["validate"] = [f"validate[{i}]" if c is not None else os.fspath(v)
                                for i, (v, c) in enumerate(zip(records, validate_columns))]
    for key, value in settings.items():
        name = _SYSTEM_RENAMED.get(key, key)
        if name in ("data", "structure", "effects", "effects_given") or not hasattr(s, name):
            raise InputError(f"'{key}': unknown setting of identify_system")
        if value is None:
            continue
        if isinstance(value, os.PathLike):
            value = os.fspath(value)
        setattr(s, name, list(value) if name in ("test_rows", "test_initial", "measures", "validate") else value)
    return SystemIdentification(*_qcar.identify_system(s, "" if model_out is None else os.fspath(model_out), force,
                                                       data_columns, validate_columns))


# --- vehicles and simulation -------------------------------------------------------------------------------

class Vehicle:
    """One corner of a vehicle: masses and spring, damper and tire laws.

    Vehicle("light") or Vehicle("heavy") (the presets), Vehicle("car.json")
    (a vehicle file), Vehicle.from_dict({...}) (the same schema). replace()
    returns a copy with masses, laws (a model file path, a ComponentModel or
    a Fit) or scaling ({"method": "similarity", "rate": ...}) changed, every
    change checked as a vehicle file would be. laws() tells the laws as the
    simulator runs them (vehicle scale, SI).
    """

    def __init__(self, preset_or_path="light", *, _native=None):
        self._native = _native if _native is not None else _qcar.Vehicle(os.fspath(preset_or_path))

    @classmethod
    def from_dict(cls, document, *, base_dir=".", source="(dict)"):
        return cls(_native=_qcar.Vehicle.from_dict(document, source, os.fspath(base_dir)))

    def replace(self, **changes):
        """A copy with changes: sprung_mass, unsprung_mass, gravity, name,
        description, spring/damper/tire (a law), spring_scaling/
        damper_scaling/tire_scaling (a scaling object as in vehicle files),
        spring_sense/damper_sense/tire_sense ("compression" or "extension":
        the sense of a law file that names none, `qcar sim --sense`)."""
        changes = {k: v.model if isinstance(v, Fit) else v for k, v in changes.items()}
        return Vehicle(_native=self._native.replace(changes))

    def laws(self, schedule=None):
        """{spring, damper, tire} -> the law the simulator runs: coefficients_si
        (SI, compression coordinates), domain_si, effects, ... A scheduled
        law's "schedule" gives its role, unit, domain_si, the slopes dc/ds
        of a scheduled polynomial, and coefficients_at_si, the input the
        coefficients are given at: schedule={role: value in SI} chooses it
        (default: the middle of the schedule's domain)."""
        return self._native.laws(dict(schedule or {}))

    def to_dict(self):
        """The vehicle file's content (file laws as absolute paths, models inlined)."""
        return self._native.to_dict()

    def save(self, path, force=False):
        _qcar.write_output(os.fspath(path), self._native.to_json(), force, "path")

    name = property(lambda self: self._native.name)
    source = property(lambda self: self._native.source)
    sprung_mass = property(lambda self: self._native.sprung_mass)
    unsprung_mass = property(lambda self: self._native.unsprung_mass)
    gravity = property(lambda self: self._native.gravity)

    def __repr__(self):
        return (f"<qcar.Vehicle {self.name!r} from {self.source}: {self.sprung_mass:g} kg sprung, "
                f"{self.unsprung_mass:g} kg unsprung>")

    def __reduce__(self):
        return (Vehicle, ("light",), {"_native": self._native})

    def __setstate__(self, state):
        self._native = state["_native"]


def presets():
    """The names of the built-in vehicles."""
    return list(_qcar.presets())


def _vehicle(vehicle):
    return vehicle._native if isinstance(vehicle, Vehicle) else os.fspath(vehicle)


class Simulation(dict):
    """One run: a dict of numpy arrays with the columns of `qcar sim --out`
    (t, road, x_s, v_s, a_s, x_u, v_u, a_u, susp_travel, tire_force; SI,
    displacements from static equilibrium); .metrics is the document
    `qcar sim --json` writes; .units the columns' units; to_csv() the text
    `qcar sim --out` writes."""

    units = _SERIES_UNITS

    def __init__(self, columns, metrics, csv):
        super().__init__(columns)
        self.metrics = metrics
        self._csv = csv

    def to_csv(self):
        return self._csv.decode()


def simulate(vehicle, road, t_end, *, dt=None, model="nonlinear", every=1, extrapolate="polynomial",
             max_steps=_qcar.DEFAULT_MAX_STEPS, max_rows=_qcar.DEFAULT_MAX_ROWS, series=True, schedule=None):
    """Runs one quarter car as `qcar sim` does; returns a Simulation.

    vehicle: a Vehicle, a preset name or a vehicle file; road: a road spec as
    `qcar sim --road` takes it ("sine:amplitude=0.02,frequency=2",
    "iso8608:class=C,speed=20", ...); t_end and dt in s (dt None: the default
    step); model: nonlinear, linear-fit or tangent-linear; series=False skips
    the time series (metrics only); schedule: for a scheduled law, {role:
    value in SI}, constant over the run (`qcar sim --schedule voltage=1.5`),
    or {role: (time in s, value in SI)}, two arrays of equal length, held
    before the first and after the last time and linear in between
    (`qcar sim --schedule voltage=FILE:COL`)."""
    columns, metrics, csv = _qcar.simulate(_vehicle(vehicle), road, t_end, dt, model, every, extrapolate,
                                           max_steps, max_rows, series, dict(schedule or {}))
    return Simulation(columns, metrics, csv)


class Comparison(dict):
    """The three models of `qcar compare`: {"nonlinear", "linear-fit",
    "tangent-linear"} -> Simulation, on one common dt; .metrics is the
    document `qcar compare --json` writes."""

    def __init__(self, runs, metrics):
        super().__init__({kind: Simulation(columns, metrics["models"][kind], csv)
                          for kind, (columns, csv) in runs.items()})
        self.metrics = metrics


def compare(vehicle, road, t_end, *, dt=None, every=1, extrapolate="polynomial", max_steps=_qcar.DEFAULT_MAX_STEPS,
            max_rows=_qcar.DEFAULT_MAX_ROWS, series=True, schedule=None):
    """Runs nonlinear, linear-fit and tangent-linear as `qcar compare` does;
    schedule as for simulate (`qcar compare --schedule`)."""
    runs, metrics = _qcar.compare(_vehicle(vehicle), road, t_end, dt, every, extrapolate, max_steps, max_rows,
                                  series, dict(schedule or {}))
    return Comparison(runs, metrics)


# --- sweeps --------------------------------------------------------------------------------------------------

class SweepSpec:
    """A sweep specification (schema qcar.sweep) as text and the name it goes
    by. SweepSpec.load(path) reads a spec file (a sweep of it equals
    `qcar sweep PATH` byte for byte); SweepSpec(dict) takes the schema as a
    dict, where "vehicle" may also be a Vehicle. Picklable: what a Dask worker
    is sent."""

    def __init__(self, document=None, *, text=None, source="spec.json"):
        if text is None:
            document = dict(document)
            if isinstance(document.get("vehicle"), Vehicle):
                document["vehicle"] = document["vehicle"].to_dict()
            text = json.dumps(document, indent=1, default=_plain)
        self.text = text
        self.source = source

    @classmethod
    def load(cls, path):
        path = os.fspath(path)
        return cls(text=_qcar.read_file(path).decode(), source=path)

    def info(self):
        """runs, sha256, parameters and metrics of the spec (it is parsed, and checked)."""
        return _qcar.spec_info(self.text, self.source)


def _plain(value):
    import numpy
    if isinstance(value, numpy.ndarray):
        return value.tolist()
    if isinstance(value, numpy.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} into a sweep spec")


class SweepResult(collections.abc.Mapping):
    """A sweep's results: a mapping of column name -> numpy array, one entry
    per run in run order (run, the parameters, the metrics with NaN where
    undefined or the run failed, status, error). .text is the result file
    `qcar sweep --out` writes for the same spec and shard, byte for byte (it
    starts with its header line); sidecar(name) the JSON sidecar written
    beside it as NAME.json (spec, hashes, runs, shard, columns and units);
    .units the columns' SI units; .counts the runs by status."""

    def __init__(self, native, shard):
        self._columns = native["columns"]
        self.units = native["units"]
        self.counts = native["counts"]
        self.text = native["text"].decode()
        self.runs = native["runs"]
        self.shard = shard
        self._identity = (native["spec_name"], native["sha256"], native["runs"], shard[0], shard[1])

    def sidecar(self, name="results.csv"):
        """The sidecar `qcar sweep --out NAME` writes beside NAME, as text."""
        return _qcar.sweep_sidecar(*self._identity, os.path.basename(os.fspath(name)), self.text)

    def __getitem__(self, key):
        return self._columns[key]

    def __iter__(self):
        return iter(self._columns)

    def __len__(self):
        return len(self._columns)

    def to_pandas(self):
        import pandas
        return pandas.DataFrame(self._columns)

    def save(self, path, force=False):
        """Writes .text to `path` and its sidecar to `path`.json (atomically,
        with qcar's output rules), as `qcar sweep --out path` does."""
        path = os.fspath(path)
        _qcar.write_output(path, self.text, force, "path")
        _qcar.write_output(path + ".json", self.sidecar(path), force, "path (its sidecar)")

    def __repr__(self):
        n = len(self["run"])
        return (f"<qcar.SweepResult {n} runs ({self.counts['ok']} ok, {self.counts['failed']} failed, "
                f"{self.counts['diverged']} diverged), shard {self.shard[0]}/{self.shard[1]}>")


def _progress_function(progress):
    """(callback(done, total), close()) for the progress argument."""
    if callable(progress):
        return progress, lambda: None
    if not progress:
        return None, lambda: None
    try:
        from tqdm import tqdm
    except ImportError:
        return None, lambda: None
    bar = {}

    def update(done, total):
        if "bar" not in bar:
            bar["bar"] = tqdm(total=total, unit="run", desc="qcar sweep")
        bar["bar"].update(done - bar["bar"].n)

    return update, lambda: bar["bar"].close() if "bar" in bar else None


def sweep(spec, *, parameters=None, road=None, t_end=None, dt=None, model=None, extrapolate=None, metrics=None,
          threads=None, shard=None, progress=True, max_steps=_qcar.DEFAULT_MAX_STEPS, max_runs=_qcar.DEFAULT_MAX_RUNS):
    """Runs a parameter sweep on the batched engine, as `qcar sweep` does.

    spec: a SweepSpec, a spec file path, or a dict with the spec file's
    schema. Or a vehicle (a Vehicle or a preset name) with `parameters`, a
    dict of equal-length arrays {parameter path: values}, one member per row
    (sampling "list"), and road, t_end (and optionally dt, model,
    extrapolate, metrics). threads: worker threads (None: all); shard=(i, n)
    runs only runs with index = i mod n; progress: True draws a tqdm bar when
    tqdm is installed, a callable gets (done, total) at most every 0.1 s.
    Ctrl-C stops the sweep within one chunk of 1024 runs. Returns a SweepResult.
    """
    if parameters is not None:
        if road is None or t_end is None:
            raise InputError("a sweep of listed members needs road and t_end")
        document = {"schema": "qcar.sweep", "version": 1, "vehicle": spec, "road": road, "t_end": t_end,
                    "sampling": {"method": "list"},
                    "axes": [{"parameter": name, "values": values} for name, values in parameters.items()]}
        for key, value in (("dt", dt), ("model", model), ("extrapolate", extrapolate), ("metrics", metrics)):
            if value is not None:
                document[key] = value
        spec = SweepSpec(document)
    elif isinstance(spec, dict):
        spec = SweepSpec(spec)
    elif not isinstance(spec, SweepSpec):
        spec = SweepSpec.load(spec)
    index, count = (0, 1) if shard is None else shard
    callback, close = _progress_function(progress)
    try:
        native = _qcar.sweep(spec.text, spec.source, index, count, threads or 0, max_steps, max_runs, callback)
    finally:
        close()
    return SweepResult(native, (index, count))


def write_output(path, text, *, force=False):
    """Writes text to path with qcar's output rules (model/output_file.h):
    a temporary file renamed into place, never over an input or a
    non-regular file, a read-only file only with force=True; "-" is stdout."""
    _qcar.write_output(os.fspath(path), text, force, "path")


def merge_sweep_shards(shards, *, out="merged", save=False, force=False):
    """Joins shard results (SweepResults, result file paths with their
    .json sidecars beside them, or (name, text, sidecar_text) triples) with
    the code of `qcar sweep merge`: the same checks (each sidecar matches its
    file, one sweep, no shard twice, no run twice, none missing) and byte for
    byte the file an unsharded sweep writes. Returns that text; `out` names
    it in messages, and save=True writes it to `out` and its sidecar to
    `out`.json, as `qcar sweep merge --out` does."""
    files = []
    for shard in shards:
        if isinstance(shard, SweepResult):
            name = f"shard-{shard.shard[0]}-of-{shard.shard[1]}.csv"
            files.append((name, shard.text, shard.sidecar(name)))
        elif isinstance(shard, tuple):
            name, text, sidecar = shard
            files.append((name, text, sidecar))
        else:
            path = os.fspath(shard)
            sidecar = path + ".json"
            files.append((path, _qcar.read_file(path).decode(),
                          _qcar.read_file(sidecar).decode() if os.path.exists(sidecar) else None))
    text, sidecar = _qcar.merge_shards(files, os.fspath(out))
    if save:
        _qcar.write_output(os.fspath(out), text, force, "out")
        _qcar.write_output(os.fspath(out) + ".json", sidecar, force, "out (its sidecar)")
    return text


def read_sweep(path):
    """Reads a sweep result file (`qcar sweep --out`, `qcar sweep merge`,
    SweepResult.save) and its sidecar: returns (columns, sidecar), columns a
    dict of name -> numpy array (numbers as float, status and error as str),
    sidecar the dict of PATH.json (spec, spec_sha256, runs, shard, columns
    with their units). The sidecar's results_sha256 is checked against the
    file's bytes."""
    import hashlib
    import numpy
    path = os.fspath(path)
    data = _qcar.read_file(path)
    with open(path + ".json") as f:
        sidecar = json.load(f)
    if sidecar.get("schema") != "qcar.sweep_results":
        raise InputError(f"{path}.json: not a qcar.sweep_results sidecar")
    if sidecar.get("results_sha256") != hashlib.sha256(data).hexdigest():
        raise InputError(f"{path}.json: 'results_sha256': does not match {path}")
    lines = data.decode().splitlines()
    header = [cell.split(" [")[0] for cell in lines[0].split(",")]
    cells = [line.split(",") for line in lines[1:]]
    columns = {}
    for k, name in enumerate(header):
        values = [row[k] for row in cells]
        if name in ("status", "error") or sidecar["columns"][k]["unit"] == "-":
            columns[name] = numpy.array(values, dtype=object)
        else:
            columns[name] = numpy.array([float(v) if v else numpy.nan for v in values])
    return columns, sidecar
