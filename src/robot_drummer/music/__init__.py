"""Music side: MIDI → drum track → kit mapping → ContactChain, segments, features, built-in songs.

Import the modules themselves (``robot_drummer.music.chain``, ``.song``, …): the package
loads none of them, so reading the kit's drum names does not load the MIDI libraries.
"""
