"""Playback tire: replays measured hub-force harmonics; FMU model identifier ``PlaybackTire``.

A second implementation of the tire role of the interface contract (docs/CONTRACT.md), built as
its own FMU (shipped as the package ``nibble_playback_tire``) to show that a tire can be swapped
by changing the SSD only. ``equations.py`` holds :class:`~.equations.PlaybackTireModel`.
"""
