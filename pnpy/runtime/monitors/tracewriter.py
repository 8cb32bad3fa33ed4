"""The trace log's writer process: step-trace batches on standard input, JSON lines on output.

Started by `pnpy.runtime.monitors.tracelog.TraceLog` as ``python -m
pnpy.runtime.monitors.tracewriter [--taken]`` (``--taken``: also ``transition_taken`` lines).
Each batch is an 8-byte length, then the pickled batch; the lines go to standard output, which
the trace log opened on its file. A module of its own, imported by nothing else, so that running
it does not import it twice.
"""

from __future__ import annotations

import io
import pickle
import sys

from pnpy.runtime.monitors.trace import TraceTranslator
from pnpy.runtime.monitors.tracelog import HEAD, lines


def main(argv: list[str] | None = None) -> int:
    """The writer process: batches on standard input, JSON lines on standard output."""
    args = sys.argv[1:] if argv is None else argv
    translator = TraceTranslator(taken="--taken" in args)
    source = sys.stdin.buffer
    out = sys.stdout
    if isinstance(out, io.TextIOWrapper):
        out.reconfigure(encoding="utf-8")
    while True:
        head = source.read(HEAD.size)
        if len(head) < HEAD.size:
            break
        (size,) = HEAD.unpack(head)
        data = source.read(size)
        if len(data) < size:
            break
        out.write(lines(translator.feed(pickle.loads(data))))  # noqa: S301 - our own run's batches, over our own pipe
        out.flush()
    out.write(lines(translator.end()))
    out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
