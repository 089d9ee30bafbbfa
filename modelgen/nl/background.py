"""File writes on a thread of their own, so that formatting the next block overlaps writing the last.

The writer's formatting loop (``_textformat``) and file writes both release the GIL, so on a machine
with two cores a large ``.nl`` costs about the longer of the two rather than their sum. Blocks are
queued in order, at most a few at a time (memory stays bounded), and an error on the thread is
raised in the caller at its next write or at ``close``.
"""
from __future__ import annotations

import queue
import threading
from typing import BinaryIO

QUEUED_BLOCKS = 4


class BackgroundWriter:
    """``write`` hands bytes to a thread that writes them to ``out`` in order. Used as a context
    manager: leaving it waits for the last block, and raises what went wrong on the thread unless
    an exception is already on its way."""

    def __init__(self, out: BinaryIO):
        self.out = out
        self.blocks: queue.Queue[bytes | None] = queue.Queue(QUEUED_BLOCKS)
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._drain, name="nl-writer", daemon=True)
        self.thread.start()

    def _drain(self) -> None:
        while (block := self.blocks.get()) is not None:
            if self.error is None:
                try:
                    self.out.write(block)
                except BaseException as error:  # raised again in the caller
                    self.error = error

    def write(self, block: bytes) -> None:
        self._raise()
        self.blocks.put(block)

    def __enter__(self) -> BackgroundWriter:
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: object) -> None:
        self.blocks.put(None)
        self.thread.join()
        if kind is None:
            self._raise()

    def _raise(self) -> None:
        if self.error is not None:
            raise OSError(f"writing {getattr(self.out, 'name', 'the .nl file')} failed: {self.error}") from self.error
