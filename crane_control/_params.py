"""Block parameters that compose like python-control's.

python-control hands every block of an interconnection the union of all the
parameters (the defaults each block declares, updated with the ``params=``
of the call).  Each block of this package therefore

* reads only the keys with its own role prefix (``crane_``, ``servo_``,
  ``hinf_``, ``refmodel_``, ``mrac_``, ``hoist_``, ``ref_``),
* raises ``KeyError`` for a key with its own prefix that it does not know
  (naming the key and the keys it accepts), so a misspelt parameter of the
  block never passes silently, and
* ignores every other key: those belong to other blocks, including a user's
  own blocks with unprefixed names such as ``"gain"``.

A key that no block of a system declares (e.g. ``"gian"`` for ``"gain"``)
is refused by the package's own simulators, which see the whole system
(:func:`check_system_params`).

Validation is done once per distinct set of the block's own values, not on
every right-hand-side call: python-control may copy the dict between calls
(``sys.dynamics`` does), but the copies hold the same value objects, so a
comparison by identity of the values is enough and stays cheap.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["ROLE_PREFIXES", "check_block_params", "check_system_params", "BlockParams"]

ROLE_PREFIXES = ("crane_", "servo_", "hinf_", "refmodel_", "mrac_", "hoist_", "ref_", "ff_", "nominal_")


def check_block_params(params: Mapping[str, Any] | None, prefix: str, allowed: Iterable[str], block: str) -> None:
    """Raise ``KeyError`` for a key with the block's prefix that the block does not accept.

    Parameters
    ----------
    params : mapping or None
        The parameters the block received (the whole shared dict).
    prefix : str
        The block's role prefix, e.g. ``"crane_"``.
    allowed : iterable of str
        The keys the block reads (all starting with ``prefix``).
    block : str
        The block's name, for the message.

    Notes
    -----
    Keys with another prefix, or none, belong to other blocks and are
    ignored, as python-control's own blocks ignore them.

    Examples
    --------
    >>> from crane_control._params import check_block_params
    >>> keys = ["hoist_omega", "hoist_zeta"]
    >>> check_block_params({"hoist_omega": 15.0, "gain": 2.0}, "hoist_", keys, "hoist")  # "gain" is another block's
    >>> check_block_params({"hoist_omga": 15.0}, "hoist_", keys, "hoist")
    Traceback (most recent call last):
        ...
    KeyError: "hoist: unknown parameter 'hoist_omga'; this block accepts ['hoist_omega', 'hoist_zeta']"
    """
    if not params:
        return
    allowed = set(allowed)
    for key in params:
        if isinstance(key, str) and key.startswith(prefix) and key not in allowed:
            raise KeyError(f"{block}: unknown parameter {key!r}; this block accepts {sorted(allowed)}")


def check_system_params(sys: Any, params: Mapping[str, Any] | None) -> None:
    """Raise ``KeyError`` for a key that no block of ``sys`` declares.

    Parameters
    ----------
    sys : control.InputOutputSystem
        The whole simulated system; ``sys.params`` is the union of the
        parameters its blocks declare (python-control builds it so).
    params : mapping or None
        The parameters of the simulation call.

    Notes
    -----
    Keys with one of the package's role prefixes are left to the blocks
    (which name their valid keys); this check catches what no block would:
    a misspelt key of a user's block.

    Examples
    --------
    >>> import control as ct
    >>> from crane_control._params import check_system_params
    >>> user = ct.nlsys(None, lambda t, x, u, params: params["gain"] * u, inputs=["u"], outputs=["y"],
    ...                 params={"gain": 1.0}, name="user")
    >>> check_system_params(user, {"gain": 2.0, "hoist_omega": 15.0})  # prefixed keys are the blocks' to check
    >>> check_system_params(user, {"gian": 2.0})
    Traceback (most recent call last):
        ...
    KeyError: "user: unknown parameter 'gian'; no block declares it (declared: ['gain'])"
    """
    if not params:
        return
    known = getattr(sys, "params", None) or {}
    for key in params:
        if not isinstance(key, str):
            raise KeyError(f"{sys.name}: parameter keys must be strings, got {key!r}")
        if key not in known and not key.startswith(ROLE_PREFIXES):
            raise KeyError(
                f"{sys.name}: unknown parameter {key!r}; no block declares it "
                f"(declared: {sorted(known)})"
            )


class BlockParams:
    """A block's view of the shared parameter dict: its own keys, validated and parsed.

    Parameters
    ----------
    prefix : str
        The block's role prefix.
    defaults : mapping
        Every key the block reads with its default value (also what the block
        declares in ``params=``, so ``sys.params`` lists them).
    block : str
        The block's name, for messages.
    parse : callable
        ``parse(values) -> settings``: validates the block's values (a dict
        with every key of ``defaults``) and returns what the right-hand side
        needs.  Called once per distinct set of values.

    Calling the object with the params dict of a right-hand-side call returns
    the parsed settings.

    Examples
    --------
    A block of one's own that reads the shared params dict as the package's
    blocks do:

    >>> import control as ct
    >>> from crane_control._params import BlockParams
    >>> def parse(values):
    ...     if not values["gain_k"] > 0:
    ...         raise ValueError(f"gain: gain_k must be > 0, got {values['gain_k']!r}")
    ...     return float(values["gain_k"])
    >>> settings = BlockParams("gain_", {"gain_k": 2.0}, "gain", parse)
    >>> block = ct.nlsys(None, lambda t, x, u, params: settings(params) * u, inputs=["u"], outputs=["y"],
    ...                  params=settings.defaults, name="gain")
    >>> block.params, block.output(0.0, [], [1.0]), block.output(0.0, [], [1.0], params={"gain_k": 4.0})
    ({'gain_k': 2.0}, array([2.]), array([4.]))
    >>> settings({"gain_kk": 4.0})
    Traceback (most recent call last):
        ...
    KeyError: "gain: unknown parameter 'gain_kk'; this block accepts ['gain_k']"
    """

    def __init__(self, prefix: str, defaults: Mapping[str, Any], block: str,
                 parse: Callable[[dict[str, Any]], Any]) -> None:
        bad = [k for k in defaults if not k.startswith(prefix)]
        if bad:
            raise ValueError(f"{block}: parameter names {bad} lack the block's prefix {prefix!r}")
        self.prefix = prefix
        self.defaults = dict(defaults)
        self.allowed = frozenset(self.defaults)
        self.block = block
        self._parse = parse
        self._last_dict: Mapping[str, Any] | None = None
        self._last_items: tuple[tuple[str, Any], ...] | None = None
        self._last_value: Any = None
        # python-control hands each block a fresh copy of the same dict at every call: its key set, and the keys
        # of it that carry the prefix, are cached, so a call looks up only the block's own keys
        self._last_keys: frozenset | None = None
        self._own_keys: tuple[str, ...] = ()
        self.default_settings = self._evaluate(())  # validates the defaults now

    def _evaluate(self, items: tuple[tuple[str, Any], ...]) -> Any:
        values = dict(self.defaults)
        values.update(items)
        return self._parse(values)

    def _own_items(self, params: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
        keys = params.keys()
        if self._last_keys is None or keys != self._last_keys:
            prefix = self.prefix
            self._last_keys = frozenset(keys)
            self._own_keys = tuple(k for k in keys if isinstance(k, str) and k.startswith(prefix))
        return tuple((k, params[k]) for k in self._own_keys)

    def __call__(self, params: Mapping[str, Any] | None) -> Any:
        if params is self._last_dict and params is not None:
            return self._last_value
        if not params:
            return self.default_settings
        items = self._own_items(params)
        if not items:
            return self.default_settings
        last = self._last_items
        if last is not None and len(items) == len(last) and all(
                a[0] == b[0] and a[1] is b[1] for a, b in zip(items, last, strict=True)):
            self._last_dict = params  # keep it alive, so its id is not reused
            return self._last_value
        check_block_params(params, self.prefix, self.allowed, self.block)
        value = self._evaluate(items)
        self._last_items, self._last_value, self._last_dict = items, value, params
        return value
