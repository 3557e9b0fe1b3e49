"""Designs from Python values: a document of sections, written as TOML and parsed like a file.

:func:`revise` is how a design is made or changed from Python (:func:`codegen.make_design`,
:func:`codegen.with_controller`, the design report's synthesized G and F): the sections are
normalized to plain TOML values, written by :mod:`codegen.design.toml_text` and read back by the
same parser and checks as a design file, so nothing reaches the C that a file could not carry,
and the design's ``sha256`` (the generated C's provenance) is reproducible.
"""

from __future__ import annotations

import copy
import numbers

from codegen.design.toml_text import document_to_toml
from codegen.errors import DesignError, Problem
from codegen.lti import TF, as_tf

__all__ = ["revise", "plain_section"]

_MAX_DEPTH = 32


def _is_system(value) -> bool:
    return isinstance(value, TF) or (type(value).__module__ or "").split(".")[0] == "control"


def _tf_table(value, path: str) -> dict:
    tf = as_tf(value, path)
    return {"num": list(tf.num), "den": list(tf.den)}


def plain_section(value, path: str, depth: int = 0):
    """``value`` in TOML's values: tables, lists, str, bool, int, float.

    A transfer-function object (``control.TransferFunction``, ``control.StateSpace``,
    :class:`~codegen.lti.TF`) becomes its ``{num, den}`` table, wherever a design file has one
    (``qft.plant`` without uncertain parameters, ``qft.sensor``, a spec's ``weight``, ...);
    numpy scalars and arrays become Python numbers and lists.

    Raises
    ------
    DesignError
        ``path: got VALUE, expected ...`` for anything else.
    """
    if depth > _MAX_DEPTH:
        raise DesignError(Problem(path, "tables or lists nested too deeply",
                                  f"at most {_MAX_DEPTH} levels of tables and lists", argument=True))
    if _is_system(value):
        return _tf_table(value, path)
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise DesignError(Problem(path, k, "tables whose keys are strings", argument=True))
            out[k] = plain_section(v, f"{path}.{k}", depth + 1)
        return out
    if hasattr(value, "tolist") and hasattr(value, "dtype"):          # a numpy array or scalar
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain_section(v, f"{path}[{i}]", depth + 1) for i, v in enumerate(value)]
    if isinstance(value, (bool, str)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    raise DesignError(Problem(path, value, "a number, string, boolean, list or table (TOML values), or a "
                                           "transfer function", argument=True))


def revise(base, *, name: str | None = None, description: str | None = None, sections: dict | None = None,
           source: str = "<python>"):
    """A design made from ``base``'s document (or an empty one) with whole sections replaced.

    Parameters
    ----------
    base : Design or None
    name, description : str, optional
        ``[design] name`` and ``description`` (applied after ``sections``).
    sections : dict
        Section name -> its table (``None`` removes the section); ``controller`` and ``prefilter``
        may be a transfer-function object.
    source : str
        What to call the result in errors and in the C's provenance.

    Raises
    ------
    DesignError
        A bad value (one line naming its path) or a design the checks refuse.
    """
    from codegen.design import Design, load_design_text

    if base is not None and not isinstance(base, Design):
        raise DesignError(Problem("base", base, "a codegen.Design (codegen.load_design(...))", argument=True))
    document = copy.deepcopy(base.document) if base is not None else {}
    # The parser judges the sections (an unknown name, a list where a table belongs) as it does a file's.
    for key, value in (sections or {}).items():
        if value is None:
            document.pop(key, None)
        elif key in ("controller", "prefilter") and not isinstance(value, dict):
            document[key] = _tf_table(value, key)
        else:
            document[key] = plain_section(value, key)
    document.setdefault("design", {})
    for key, value in (("name", name), ("description", description)):
        if value is not None:
            if not isinstance(value, str):
                raise DesignError(Problem(key, value, "a string", argument=True))
            document["design"][key] = value
    return load_design_text(document_to_toml(document).encode("utf-8"), source)
