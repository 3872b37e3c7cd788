"""The drumming MDP, written once for every backend (it imports no simulator engine).

* :mod:`.terms` — the term table: every observation and reward term by name, its
  function and parameters, which observations are sensed; the mjlab config factory
  (:mod:`robot_drummer.tasks.drumming.drumming_env_cfg`) and the native env
  (:mod:`robot_drummer.native.env`) are both built from it;
* :mod:`.episode` — what the options make of a song: segments, lookahead, the song
  state's config, the planner data an env reads;
* :mod:`.song` — the song state (:class:`~.song.SongTimeline`) both backends step;
* :mod:`.layout` — several songs on one timeline, and the planner's tables on it.
"""
