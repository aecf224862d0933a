"""MuJoCo scene assembly (MjSpec), contacts, rendering."""

from hoi_gym.sim.contacts import contact_pair_links, hand_contacts, link_contacts, link_distances, link_of_geom
from hoi_gym.sim.control import critical_damping, set_pd_gains
from hoi_gym.sim.objects import add_object
from hoi_gym.sim.render import HumanViewer, SceneRenderer, has_display
from hoi_gym.sim.scene import TIMESTEP, HandIndex, Scene, add_table, build_scene, new_spec

__all__ = ["TIMESTEP", "HandIndex", "HumanViewer", "Scene", "SceneRenderer", "has_display", "add_object", "add_table", "build_scene",
           "contact_pair_links", "critical_damping", "hand_contacts", "link_contacts", "link_distances", "link_of_geom", "new_spec", "set_pd_gains"]
