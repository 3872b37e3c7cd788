"""Simulation: the G1 drummer, the kit, hit detection, tip IK, the compiled scene, shared names.

No module here imports mjlab when it is imported: mjlab (its G1, entities, sensors and scene compiler)
is imported by the functions that build an mjlab scene, which import ``mjlab`` itself first (its
``__init__`` loads this project's task entry point, which imports these modules), and by
:mod:`.sensors`, which only ``tasks/`` and those functions import. A compiled scene and the rest pose
are cached on disk (:mod:`.cache`): the native backend and the planner find them there without mjlab.
"""
