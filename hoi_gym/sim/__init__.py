"""MuJoCo scene assembly (MjSpec), contacts, rendering."""

from hoi_gym.sim.contacts import hand_contacts, link_of_geom
from hoi_gym.sim.render import SceneRenderer
from hoi_gym.sim.scene import TIMESTEP, HandIndex, Scene, add_table, build_scene, new_spec

__all__ = ["TIMESTEP", "HandIndex", "Scene", "SceneRenderer", "add_table", "build_scene",
           "hand_contacts", "link_of_geom", "new_spec"]
