"""Validation of block parameters.

python-control hands the whole parameter dict of an interconnected system to
every block.  Each of our blocks therefore reads only keys prefixed by its
role (``crane_``, ``servo_``, ``hinf_``, ``refmodel_``, ``mrac_``, ``hoist_``,
``ref_``) and rejects keys with its own prefix that it does not know, and
keys with no known prefix at all, so a misspelt parameter never passes
silently.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ["ROLE_PREFIXES", "check_block_params", "ParamChecker"]

ROLE_PREFIXES = ("crane_", "servo_", "hinf_", "refmodel_", "mrac_", "hoist_", "ref_", "sim_")


def check_block_params(params: Mapping[str, Any] | None, prefix: str, allowed: Iterable[str], block: str) -> None:
    """Raise ``KeyError`` for a parameter key that block ``block`` cannot accept.

    Parameters
    ----------
    params : mapping or None
        The parameters the block received.
    prefix : str
        The block's role prefix, e.g. ``"crane_"``.
    allowed : iterable of str
        The keys the block reads (all starting with ``prefix``).
    block : str
        The block's name, for the message.
    """
    if not params:
        return
    allowed = set(allowed)
    for key in params:
        if not isinstance(key, str):
            raise KeyError(f"{block}: parameter keys must be strings, got {key!r}")
        if key.startswith(prefix):
            if key not in allowed:
                raise KeyError(
                    f"{block}: unknown parameter {key!r}; this block accepts {sorted(allowed)}"
                )
        elif not key.startswith(ROLE_PREFIXES):
            raise KeyError(
                f"{block}: unknown parameter {key!r}; parameters must start with one of "
                f"{list(ROLE_PREFIXES)} (this block accepts {sorted(allowed)})"
            )


class ParamChecker:
    """Cache of the last validated parameter dict.

    python-control passes the same dict object to every call of a simulation;
    validating it once per object keeps the right-hand side cheap.
    """

    def __init__(self, prefix: str, allowed: Iterable[str], block: str) -> None:
        self.prefix = prefix
        self.allowed = frozenset(allowed)
        self.block = block
        self._last: Mapping[str, Any] | None = None  # keeps the object alive, so ids are not reused

    def __call__(self, params: Mapping[str, Any] | None) -> None:
        if params is self._last:
            return
        check_block_params(params, self.prefix, self.allowed, self.block)
        self._last = params
