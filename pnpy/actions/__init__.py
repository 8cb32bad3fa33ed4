"""Actions: the API implementations write, their registry, bindings files and the executor adapter.

    from pnpy.actions import Action, Param, bind, load_bindings

See docs/actions.md for the lifecycle, the registry's reference forms and the bindings format.
"""

from pnpy.actions.adapter import DEFAULT_TIMEOUT, ActionFactory, ActionSpec, BoundAction, bind
from pnpy.actions.api import Action, ActionContext, ActionFailed, ThreadedAction
from pnpy.actions.bindings import BindingError, Bindings, load_bindings, parse_bindings
from pnpy.actions.lifecycle import Lifecycle
from pnpy.actions.params import Args, Param, ParamError
from pnpy.actions.registry import ENTRY_POINT_GROUP, Registry, RegistryError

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
