"""A study as Python gives it: a dict in the shape of the TOML study file, or a file's path.

``{"samples": 50, "task": {"kp": 15}, "uncertainty": {"model": "compare"}}``
is the file ``samples = 50`` / ``[task] kp = 15`` / ``[uncertainty] model =
"compare"``. This module only reads the study into that dict; the rules
(unknown names, types, ranges, defaults) live in the core, which the native
extension applies, so a dict is refused with exactly the words of
``rmuq run`` on the same file.
"""

from __future__ import annotations

import json
import os
import pathlib
import tomllib
from collections.abc import Mapping
from typing import Any, Union

StudyLike = Union[Mapping[str, Any], str, os.PathLike]
"""A study dict, or the path of a TOML study file."""


def load(path: str | os.PathLike) -> dict[str, Any]:
    """Reads a TOML study file into a dict, with its file-relative fields
    resolved against the file's directory (:func:`_relative_to`)."""
    path = pathlib.Path(path)
    with open(path, "rb") as f:
        return _relative_to(tomllib.load(f), path.resolve().parent)


def resolve(study: StudyLike) -> dict[str, Any]:
    """The study dict of ``study``: a dict as it is, a path read as TOML.

    A study read from a file goes through :func:`load`, which resolves its
    file-relative fields (a URDF robot's file) in one place.
    """
    if isinstance(study, (str, os.PathLike)):
        return load(study)
    if isinstance(study, Mapping):
        return dict(study)
    raise TypeError(f"a study is a dict or the path of a TOML file, not {type(study).__name__}")


# The largest URDF document a study may carry (src/plan/bounds.rs, MAX_URDF_BYTES).
MAX_URDF_BYTES = 128 << 10


def _relative_to(study: dict[str, Any], directory: pathlib.Path) -> dict[str, Any]:
    """Reads a URDF robot's ``mechanism.urdf`` (relative to the study file)
    into ``mechanism.urdf_text``, so that a server receives the robot itself
    and never opens a path of this machine, as ``rmuq run`` does."""
    mech = study.get("mechanism")
    if isinstance(mech, dict) and isinstance(mech.get("urdf"), str) and "urdf_text" not in mech:
        file = directory / mech["urdf"]
        try:
            size = file.stat().st_size
            if size > MAX_URDF_BYTES:
                raise ValueError(f"mechanism.urdf: {file} has {size} bytes; at most {MAX_URDF_BYTES} are allowed")
            mech["urdf_text"] = file.read_text(encoding="utf-8")
        except OSError as e:
            raise ValueError(f"mechanism.urdf: cannot read {file}: {e}") from e
    return study


def to_json(study: StudyLike) -> str:
    """The study as JSON text, the form the native extension reads."""
    return json.dumps(resolve(study), default=_plain, allow_nan=True)


def value_json(value: Any) -> str:
    """One field's value (a design override) as JSON text."""
    return json.dumps(value, default=_plain, allow_nan=True)


def _plain(x: Any) -> Any:
    # numpy scalars and arrays (an optimiser's points) become plain numbers.
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not a number, a string, a list or a table")
