"""Hyper-parameters as in scikit-learn: ``get_params``, ``set_params`` and ``clone``.

A class that mixes in :class:`Params` stores each ``__init__`` argument under its own name
and changes nothing else in ``__init__`` (no fitted state), so that its parameters can be
read back from the signature. Nested estimators (a reconstructor's ``map``) are addressed
with ``<component>__<parameter>``, as in scikit-learn pipelines.
"""

from __future__ import annotations

import copy
import inspect
from typing import Any

__all__ = ["Params", "clone"]


class Params:
    """Mixin: ``get_params`` / ``set_params`` from the ``__init__`` signature."""

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        names = []
        for name, p in sig.parameters.items():
            if name == "self":
                continue
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise TypeError(
                    f"{cls.__name__}.__init__ takes *args or **kwargs; get_params needs "
                    "every hyper-parameter named in the signature."
                )
            names.append(name)
        return names

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor arguments, and with ``deep`` those of nested estimators.

        Returns:
            ``{name: value}``, with ``<name>__<param>`` keys for nested estimators.
        """
        out: dict[str, Any] = {}
        for name in self._param_names():
            if not hasattr(self, name):
                raise AttributeError(
                    f"{type(self).__name__} does not store its argument {name!r} as an "
                    "attribute of the same name; get_params needs it."
                )
            value = getattr(self, name)
            out[name] = value
            if deep and hasattr(value, "get_params") and not isinstance(value, type):
                out.update({f"{name}__{k}": v for k, v in value.get_params(deep=True).items()})
        return out

    def set_params(self, **params: Any) -> Params:
        """Set constructor arguments (``name`` or ``<component>__<name>``); returns self.

        The object is rebuilt through ``__init__`` with the new values, so each value is
        validated as at construction. Fitted state is kept only by nested components that
        are not changed; refit after changing a hyper-parameter.
        """
        if not params:
            return self
        valid = self._param_names()
        own: dict[str, Any] = {}
        nested: dict[str, dict[str, Any]] = {}
        for key, value in params.items():
            name, sep, sub = key.partition("__")
            if name not in valid:
                raise ValueError(
                    f"Invalid parameter {name!r} for {type(self).__name__}; valid parameters: "
                    f"{', '.join(valid) or '(none)'}."
                )
            if sep:
                nested.setdefault(name, {})[sub] = value
            else:
                own[name] = value
        for name, sub_params in nested.items():
            component = own.get(name, getattr(self, name))
            if not hasattr(component, "set_params"):
                raise ValueError(
                    f"{type(self).__name__}.{name} ({type(component).__name__}) has no "
                    "set_params; set the whole component instead."
                )
            own[name] = component.set_params(**sub_params)
        current = self.get_params(deep=False)
        current.update(own)
        # Validate on a new object first, so that a refused value leaves self as it was.
        type(self)(**current)
        type(self).__init__(self, **current)
        return self


def clone(estimator: Any) -> Any:
    """An unfitted copy with the same hyper-parameters (nested estimators cloned too).

    Objects without ``get_params`` (e.g. a user's trainable ``nn.Module``) are deep-copied,
    weights included: there is no way to rebuild them unfitted from their arguments.
    """
    if not hasattr(estimator, "get_params") or isinstance(estimator, type):
        return copy.deepcopy(estimator)
    params = {k: clone(v) for k, v in estimator.get_params(deep=False).items()}
    return type(estimator)(**params)
