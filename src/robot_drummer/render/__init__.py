"""Rendering: performance MIDI, audio, video and plots."""
