"""MuJoCo scene assembly (MjSpec), contacts, rendering."""

from hoi_gym.sim.contacts import (contact_links, contact_pair_links, hand_contacts, hands_pair_links, hands_penetration,
                                  link_contacts, link_distances, link_forces, link_of_geom, pair_link_map)
from hoi_gym.sim.control import critical_damping, lagging_gains, set_pd_gains
from hoi_gym.sim.objects import add_object
from hoi_gym.sim.render import HumanViewer, SceneRenderer, has_display
from hoi_gym.sim.parts import (ArticulatedIndex, ArticulatedObject, Floor, Hand, HandIndex, Light, ObjectIndex, Panda,
                               PoseTracker, RigidObject, Table, TableIndex, TrackerIndex)
from hoi_gym.sim.scene import (TIMESTEP, Scene, build_scene, hand_articulated_scene, hand_object_scene, handover_scene,
                               new_spec)

__all__ = ["TIMESTEP", "ArticulatedIndex", "ArticulatedObject", "Floor", "Hand", "HandIndex", "HumanViewer", "Light",
           "ObjectIndex", "Panda", "PoseTracker", "RigidObject", "Scene", "SceneRenderer", "Table", "TableIndex",
           "TrackerIndex", "add_object", "build_scene", "hand_articulated_scene", "hand_object_scene", "handover_scene",
           "has_display", "contact_links", "contact_pair_links", "critical_damping", "hand_contacts",
           "hands_pair_links", "hands_penetration", "lagging_gains", "link_contacts", "link_distances", "link_forces",
           "link_of_geom", "new_spec", "pair_link_map", "set_pd_gains"]
