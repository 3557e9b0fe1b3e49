"""The design file: loading, validation, and the built-in paper design.

>>> from codegen.design import load_design
>>> d = load_design()            # the paper's pendulum design
>>> d.controller.num             # G(s) numerator, descending powers of s
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from codegen.design.schema import (ActuatorSpec, Design, EncoderSpec, LimitsSpec, PayloadSpec, PlantSpec, SamplingSpec,
                                   SimulationSpec, parse_design)
from codegen.errors import DesignError, Problem

__all__ = ["load_design", "load_design_text", "builtin_design_names", "Design", "PlantSpec", "PayloadSpec",
           "SamplingSpec", "EncoderSpec", "ActuatorSpec", "LimitsSpec", "SimulationSpec", "BUILTIN_DEFAULT"]

BUILTIN_DEFAULT = "pendulum"


def builtin_design_names() -> list[str]:
    """Names of the design files shipped inside the package."""
    folder = resources.files("codegen.design") / "builtin"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_design_text(data: bytes, source: str) -> Design:
    """Parse and validate design-file bytes (TOML)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise DesignError(Problem(source, f"byte {exc.start}", "a UTF-8 text file")) from None
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise DesignError(Problem(source, str(exc), "valid TOML")) from None
    except ValueError as exc:
        # tomllib converts integers with int(): one of more than sys.get_int_max_str_digits()
        # (4300) digits raises ValueError, not TOMLDecodeError.
        raise DesignError(Problem(source, _first_line(exc), "valid TOML with integers of at most 4300 digits")) from None
    except RecursionError:
        # tomllib parses nested arrays and inline tables recursively.
        raise DesignError(Problem(source, "arrays or inline tables nested too deeply",
                                  "valid TOML nested at most a few hundred levels")) from None
    try:
        return parse_design(document, source=source, data=data)
    except RecursionError:
        # A value nested almost to the interpreter's limit passes tomllib but not repr() or a walk.
        raise DesignError(Problem(source, "arrays or inline tables nested too deeply",
                                  "a design file nested at most a few hundred levels")) from None


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__


def load_design(path: str | Path | None = None) -> Design:
    """Load a design file, or the built-in paper design when ``path`` is None.

    ``path`` may also be ``"builtin:<name>"`` for another shipped design.

    Raises
    ------
    DesignError
        One problem per bad field; also when the file cannot be read.
    """
    if path is None or (isinstance(path, str) and path.startswith("builtin:")):
        name = BUILTIN_DEFAULT if path is None else path.split(":", 1)[1]
        if name not in builtin_design_names():
            raise DesignError(Problem("--design", path, f"one of builtin:{', builtin:'.join(builtin_design_names())} or a file path"))
        data = (resources.files("codegen.design") / "builtin" / f"{name}.toml").read_bytes()
        return load_design_text(data, f"<builtin:{name}>")
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise DesignError(Problem("--design", str(path), f"a readable design file ({exc.strerror})")) from None
    return load_design_text(data, str(p))
