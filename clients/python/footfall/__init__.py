"""footfall: walk animation over arbitrary terrain, from Python.

    from footfall import Client, LocalEngine, Rig, Walk, Terrain, FootfallError, FootfallTimeout

- ``Terrain``: a terrain's samples (point + normal), read from either file
  format or made from arrays; its content ``id`` equals the engine's.
- ``Rig``: a character (the biped, quadruped, hexapod and spider templates,
  or your own), written as the engine writes it.
- ``Walk``: a generated walk (the steps, a track of keys per foot and for the
  body, and for each upper-body node its rig declares, the warnings), read from and written back to the engine's JSON byte
  for byte.
- ``Client``: a Footfall farm (a broker and workers, proto/PROTOCOL.md):
  uploads terrains once, walks, queries, batches with many jobs in flight,
  and never hangs when the farm is gone.
- ``LocalEngine``: the same walks and queries run by the C ``footfall``
  command on this machine, with no farm.

Errors are ``FootfallError`` (``.code``, ``.message``); a farm that does not
answer raises ``FootfallTimeout``. ``footfall.maya`` and ``footfall.sampling``
(import them by name) apply walks in Maya and sample meshes into terrains.
Run ``python3 -m footfall --help`` for the command line.
"""

import importlib

from .errors import BatchError, FootfallError, FootfallTimeout

__version__ = "0.4.0"

# Where each name lives. They are imported when first used, so that
# `python3 -m footfall --help` (and a Maya or Blender start-up) does not pay
# for numpy and ZeroMQ until a terrain or a farm is really needed.
_LAZY = {"Client": "client", "LocalEngine": "local", "Rig": "rig", "RigBody": "rig",
         "RigFoot": "rig", "RigNode": "rig", "RigReach": "rig", "RigSole": "rig", "Walk": "walk",
         "Step": "walk", "Track": "walk", "NodeTrack": "walk", "Key": "walk", "Terrain": "terrain", "format_number": "number"}

__all__ = ["Client", "LocalEngine", "Rig", "RigBody", "RigFoot", "RigNode", "RigReach", "RigSole",
           "Walk", "Step", "Track", "NodeTrack", "Key", "Terrain", "FootfallError", "FootfallTimeout", "BatchError",
           "format_number"]


def __getattr__(name):
    if name not in _LAZY:
        raise AttributeError(f"module 'footfall' has no attribute '{name}'")
    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
