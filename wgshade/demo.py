"""The built-in demo scene: the lecture at a glance.

Flat, Gouraud and Phong shading side by side on the same coarse sphere, under
a point light, a directional light and a spot light: facets, the Gouraud
highlight that a big polygon loses, and the Phong highlight that survives.
"""

import tomllib

from .scene.loading import scene_from_dict

DEMO_TOML = """
[render]
width = 768
height = 256
background = [0.02, 0.02, 0.03]

[camera]
eye = [0, 0, 7]
target = [0, 0, 0]
fov_y = 30

[lighting]
model = "phong"
global_ambient = [0.1, 0.1, 0.1]

[[light]]            # warm point light, up and to the right, gently attenuated
type = "point"
position = [4, 3, 5]
diffuse = [1.0, 0.9, 0.8]
specular = [1, 1, 1]
attenuation = [1, 0.02, 0.002]

[[light]]            # dim blue sun from the left
type = "directional"
direction = [1, -0.2, -0.4]
diffuse = [0.15, 0.2, 0.45]
specular = [0.2, 0.2, 0.4]

[[light]]            # green spot from below, its cone's edge across the spheres
type = "spot"
position = [0, -6, 5]
direction = [0, 1.05, -1]
cutoff = 25
exponent = 4
diffuse = [0.2, 0.8, 0.3]
specular = [0.3, 1.0, 0.4]

[[object]]
shape = "sphere"
shading = "flat"
segments = 12
rotate = [90, 0, 0]
translate = [-2.3, 0, 0]
[object.material]
diffuse = [0.8, 0.3, 0.25]
specular = [0.6, 0.6, 0.6]
shininess = 40

[[object]]
shape = "sphere"
shading = "gouraud"
segments = 12
rotate = [90, 0, 0]
[object.material]
diffuse = [0.8, 0.3, 0.25]
specular = [0.6, 0.6, 0.6]
shininess = 40

[[object]]
shape = "sphere"
shading = "phong"
segments = 12
rotate = [90, 0, 0]
translate = [2.3, 0, 0]
[object.material]
diffuse = [0.8, 0.3, 0.25]
specular = [0.6, 0.6, 0.6]
shininess = 40
"""


def demo_scene():
    """The demo as a validated :class:`wgshade.Scene`."""
    return scene_from_dict(tomllib.loads(DEMO_TOML), source="<demo>")
