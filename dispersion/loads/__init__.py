"""Loads: the nominal ascent, the batched fly-through and its criteria (in progress).

So far: the standard atmosphere the ascent schedule derives dynamic pressure from.
"""
