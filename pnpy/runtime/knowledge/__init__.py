"""The knowledge base guards read: fluents, events with a time to live, built-in time conditions
and pluggable sources. See docs/actions.md ("Conditions")."""

from pnpy.core.builtin_conditions import ActionClock, parse_builtin
from pnpy.runtime.knowledge.kb import KnowledgeBase
from pnpy.runtime.knowledge.sources import CallableSource, DictSource, PushSource, guard_source

__all__ = ["ActionClock", "CallableSource", "DictSource", "KnowledgeBase", "PushSource", "guard_source", "parse_builtin"]
