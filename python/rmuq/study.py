"""A study written as a Python dict, in the shape of the TOML study file.

``{"samples": 50, "task": {"kp": 15}, "uncertainty": {"model": "compare"}}``
is the file ``samples = 50`` / ``[task] kp = 15`` / ``[uncertainty] model =
"compare"``. This module only moves the dict into the ``rmuq.v1.Study``
message, keeping "not given" as not given: defaults and every range check
stay on the server (the same rules as ``rmuq run``), which names a refused
field by the same dotted path. Unknown keys are refused here, as the TOML
reader refuses them.
"""

import pathlib
import tomllib

_SCALARS = {
    "": {"name": str, "samples": int, "seed": int, "window_steps": int},
    "mechanism": {"kind": str},
    "task": {"t_end": float, "dt": float, "trajectory": str, "duration": float},
    "uncertainty": {"model": str},
    "uncertainty.parametric": {"resample": str, "max_redraws": int},
    "uncertainty.random_matrix": {"ensemble": str},
    "uncertainty.calibration": {"samples": int, "sigma_max": float},
}


def load(path):
    """Reads a TOML study file into a dict."""
    with open(pathlib.Path(path), "rb") as f:
        return tomllib.load(f)


def _section(path, value, allowed):
    if not isinstance(value, dict):
        raise ValueError(f"{path or 'study'}: expected a table (dict), got {type(value).__name__}")
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        where = f"{path}." if path else ""
        raise ValueError(f"{where}{unknown[0]}: unknown field; expected one of {', '.join(sorted(allowed))}")
    return value


def _number(path, x):
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"{path}: expected a number, got {x!r}")
    return float(x)


def _set_scalars(message, path, values):
    for key, kind in _SCALARS[path].items():
        if key in values:
            x = values[key]
            prefix = f"{path}." if path else ""
            if kind is float:
                x = _number(prefix + key, x)
            elif kind is int and (isinstance(x, bool) or not isinstance(x, int)):
                raise ValueError(f"{prefix}{key}: expected an integer, got {x!r}")
            elif kind is str and not isinstance(x, str):
                raise ValueError(f"{prefix}{key}: expected a string, got {x!r}")
            setattr(message, key, x)


def _numbers(message, path, x):
    """A number (broadcast over a group) or a list of numbers."""
    if isinstance(x, (list, tuple)):
        message.list.values.extend(_number(f"{path}[{i}]", v) for i, v in enumerate(x))
        message.list.SetInParent()
    else:
        message.scalar = _number(path, x)


def _list(message, path, x):
    if not isinstance(x, (list, tuple)):
        raise ValueError(f"{path}: expected a list of numbers, got {x!r}")
    message.values.extend(_number(f"{path}[{i}]", v) for i, v in enumerate(x))
    message.SetInParent()


def _sigma(message, path, x):
    """A constant, a table of [t, sigma] rows, or "calibrated"."""
    if x == "calibrated":
        message.calibrated.SetInParent()
    elif isinstance(x, (list, tuple)):
        message.table.SetInParent()
        for i, row in enumerate(x):
            if not isinstance(row, (list, tuple)) or len(row) != 2:
                raise ValueError(f"{path}[{i}]: expected a [t, sigma] row, got {row!r}")
            point = message.table.rows.add()
            point.t = _number(f"{path}[{i}]", row[0])
            point.sigma = _number(f"{path}[{i}]", row[1])
    else:
        message.constant = _number(path, x)


def _overrides(target, path, values):
    if not isinstance(values, dict):
        raise ValueError(f"{path}: expected a table of parameter names")
    for name, x in values.items():
        _numbers(target[name], f"{path}.{name}", x)


def to_message(study, study_pb2):
    """The ``rmuq.v1.Study`` message for a study dict."""
    top = _section("", study, [*_SCALARS[""], "mechanism", "task", "uncertainty"])
    m = study_pb2.Study()
    _set_scalars(m, "", top)
    if "mechanism" in top:
        mech = _section("mechanism", top["mechanism"], ["kind", "parameters"])
        m.mechanism.SetInParent()
        _set_scalars(m.mechanism, "mechanism", mech)
        if "parameters" in mech:
            _overrides(m.mechanism.parameters, "mechanism.parameters", mech["parameters"])
    if "task" in top:
        task = _section("task", top["task"], [*_SCALARS["task"], "z0", "z_end", "kp", "kd"])
        m.task.SetInParent()
        _set_scalars(m.task, "task", task)
        for key in ("z0", "z_end"):
            if key in task:
                _list(getattr(m.task, key), f"task.{key}", task[key])
        for key in ("kp", "kd"):
            if key in task:
                _numbers(getattr(m.task, key), f"task.{key}", task[key])
    if "uncertainty" in top:
        unc = _section("uncertainty", top["uncertainty"], ["model", "parametric", "random_matrix", "calibration"])
        m.uncertainty.SetInParent()
        _set_scalars(m.uncertainty, "uncertainty", unc)
        if "parametric" in unc:
            par = _section("uncertainty.parametric", unc["parametric"], ["resample", "max_redraws", "std"])
            m.uncertainty.parametric.SetInParent()
            _set_scalars(m.uncertainty.parametric, "uncertainty.parametric", par)
            if "std" in par:
                _overrides(m.uncertainty.parametric.std, "uncertainty.parametric.std", par["std"])
        if "random_matrix" in unc:
            path = "uncertainty.random_matrix"
            rm = _section(path, unc["random_matrix"], ["ensemble", "sigma_m", "sigma_c", "sigma_e"])
            m.uncertainty.random_matrix.SetInParent()
            _set_scalars(m.uncertainty.random_matrix, path, rm)
            for key in ("sigma_m", "sigma_c", "sigma_e"):
                if key in rm:
                    _sigma(getattr(m.uncertainty.random_matrix, key), f"{path}.{key}", rm[key])
        if "calibration" in unc:
            path = "uncertainty.calibration"
            cal = _section(path, unc["calibration"], list(_SCALARS[path]))
            m.uncertainty.calibration.SetInParent()
            _set_scalars(m.uncertainty.calibration, path, cal)
    return m
