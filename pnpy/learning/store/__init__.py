"""SQLite episode store: every robot run, step by step, in one durable file.

Months of museum tours end up here: episodes, the (state, action, next
state, reward) steps that rebuild a learner, the engagement measured during
each action, and the learner's settings. Only the standard library's
``sqlite3`` is used.

Guarantees (see docs/store.md):

* every ``record_*`` / ``begin`` / ``end`` call is its own committed, fsynced
  transaction, so a run killed at any moment loses at most the call in flight;
* an episode whose writing process died is marked ``aborted`` the next time a
  writer opens the file;
* the schema is versioned and migrated forward atomically on open;
* WAL journaling lets a reader (``read_only=True``) read while a writer writes.

Modules: `episodes` (`EpisodeStore`: the SQL and its transactions), `records` (the rows it
hands out, its outcomes, `StoreError`), `schema` (the versioned layout and its migrations),
`liveness` (whether an episode's writer still runs), `validation` (checks of the values
written), `export` (CSV export and backup).
"""

from pnpy.learning.store.episodes import EpisodeStore
from pnpy.learning.store.records import (
    KNOWN_OUTCOMES,
    ActionEngagement,
    Episode,
    Step,
    StoreError,
    Transition,
)

__all__ = [
    "ActionEngagement",
    "Episode",
    "EpisodeStore",
    "KNOWN_OUTCOMES",
    "Step",
    "StoreError",
    "Transition",
]
