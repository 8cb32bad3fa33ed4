"""Actions: the API implementations write, their registry, bindings files and the executor adapter.

    from pnpy.runtime.actions import Action, Param, bind, load_bindings

See docs/actions.md for the lifecycle, the registry's reference forms and the bindings format.
"""

from pnpy.runtime.actions.adapter import DEFAULT_TIMEOUT, ActionFactory, ActionSpec, BoundAction, bind
from pnpy.runtime.actions.api import Action, ActionContext, ActionFailed, ThreadedAction
from pnpy.runtime.actions.bindings import BindingError, Bindings, load_bindings, parse_bindings
from pnpy.runtime.actions.lifecycle import Lifecycle
from pnpy.runtime.actions.params import Args, Param, ParamError
from pnpy.runtime.actions.registry import ENTRY_POINT_GROUP, Registry, RegistryError

__all__ = [
    "DEFAULT_TIMEOUT",
    "ENTRY_POINT_GROUP",
    "Action",
    "ActionContext",
    "ActionFactory",
    "ActionFailed",
    "ActionSpec",
    "Args",
    "BindingError",
    "Bindings",
    "BoundAction",
    "Lifecycle",
    "Param",
    "ParamError",
    "Registry",
    "RegistryError",
    "ThreadedAction",
    "bind",
    "load_bindings",
    "parse_bindings",
]
