"""The live web viewer (``pnpy view``, ``pnpy run --view``): a local page that shows a run.

- `pnpy.viewer.state`: what the page shows (marking, running actions, last events, engagement),
  built from events in the JSONL log's form; no web part;
- `pnpy.viewer.live`: the executor side of a live run (`LiveSink`: appends, never serialises) and
  the server side (`LiveFeed`: frames from the sink's events and the executor's marking);
- `pnpy.viewer.replay`: frames of a JSONL log, one per step (`ReplayFeed`);
- `pnpy.viewer.drawing`: the plan's SVG (the drawing `pnpy render` makes);
- `pnpy.viewer.server`: the aiohttp server (page, plan, frames as server-sent events) on its
  own thread.

Only `pnpy.viewer.server` imports aiohttp (the ``view`` extra), and only when a server is made.
See docs/viewer.md.
"""

DEFAULT_HOST = "127.0.0.1"
"""The viewer binds to loopback unless told otherwise: the page is for this machine."""
DEFAULT_PORT = 8765
