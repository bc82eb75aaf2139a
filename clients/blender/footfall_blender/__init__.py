"""Footfall for Blender: walk a character's feet and body over a terrain mesh.

Pick the terrain mesh, the feet (empties or IK targets) and the body in the
3D view's sidebar (N), Footfall tab, and, if you like, the upper body's
nodes (pelvis, chest, head, arms, knee targets, ...: objects or pose bones);
set the steps and sizes; Generate. The mesh is sampled at the point
separation, the walk is made by the footfall command on this machine or on
a Footfall farm, and the keys land on the objects and bones. See
docs/clients/blender.md.

The add-on runs on the footfall Python package (clients/python): installed,
on PYTHONPATH, or beside this add-on in the Footfall source tree.
"""

bl_info = {
    "name": "Footfall",
    "author": "Footfall",
    "version": (0, 4, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > Footfall",
    "description": "Walk animation over arbitrary terrain: feet planted on the mesh, "
                   "step after step",
    "category": "Animation",
}

import os
import sys


def _find_footfall():
    """Make the footfall package importable: as installed, else from the
    source tree this add-on sits in (clients/blender/.. /python)."""
    try:
        import footfall  # noqa: F401
        return
    except ImportError:
        pass
    # realpath, not abspath: the add-on is usually a link in Blender's
    # add-ons folder, and the package sits beside the link's target.
    here = os.path.dirname(os.path.realpath(__file__))
    tree = os.path.normpath(os.path.join(here, "..", "..", "python"))
    if os.path.isfile(os.path.join(tree, "footfall", "__init__.py")) and tree not in sys.path:
        sys.path.append(tree)


_find_footfall()

from . import operators, panel, properties  # noqa: E402

_MODULES = (properties, operators, panel)


def register():
    for module in _MODULES:
        module.register()


def unregister():
    for module in reversed(_MODULES):
        module.unregister()
