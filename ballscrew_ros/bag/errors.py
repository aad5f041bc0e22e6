"""The one exception of the bag tools: a ValueError whose message says what is wrong with the bag."""

from __future__ import annotations


class BagError(ValueError):
    """A path that is no bag, a damaged/truncated bag, or a bag without the topics a tool needs."""
