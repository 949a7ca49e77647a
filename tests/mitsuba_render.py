"""Renders a Mitsuba 3 scene to a linear EXR with the CPU scalar_rgb variant.

Usage: mitsuba_render.py SCENE.xml OUT.exr
"""
import sys
import mitsuba as mi

mi.set_variant("scalar_rgb")
scene = mi.load_file(sys.argv[1])
image = mi.render(scene)
mi.util.write_bitmap(sys.argv[2], image)
