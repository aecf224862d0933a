"""Bad input to the articulated-object API: ArticulatedAsset's fields, the generator's arguments,
and URDF files that are no two-part object (one test per error)."""

import dataclasses

import numpy as np
import pytest
import trimesh

from hoi_gym.objects import from_urdf, load_articulated, procedural_articulated


@pytest.fixture(scope="module")
def laptop():
    return load_articulated("arctic/laptop")


# --- ArticulatedAsset -------------------------------------------------------------------------


@pytest.mark.parametrize("changes, error, message", [
    ({"limits": (1.0, 1.0)}, ValueError,
     r"arctic/laptop: limits must be \(lower, upper\) with lower < upper, got \[1.0, 1.0\]"),
    ({"limits": (2.0, 0.0)}, ValueError, "lower < upper"),
    ({"limits": (0.0, np.nan)}, ValueError, "arctic/laptop: limits contains NaN or inf"),
    ({"limits": (0.0, 1.0, 2.0)}, ValueError, r"arctic/laptop: limits: expected shape \(2,\)"),
    ({"axis": (0.0, 0.0, 2.0)}, ValueError,
     r"arctic/laptop: axis must be a unit vector, got \[0.0, 0.0, 2.0\] \(norm 2\)"),
    ({"axis": (0.0, 0.0, 0.0)}, ValueError, "axis must be a unit vector"),
    ({"axis": (np.nan, 0.0, 1.0)}, ValueError, "arctic/laptop: axis contains NaN"),
    ({"anchor": (0.0, np.inf, 0.0)}, ValueError, "arctic/laptop: anchor contains NaN or inf"),
    ({"damping": -0.1}, ValueError, "arctic/laptop: damping must be >= 0"),
    ({"frictionloss": np.nan}, ValueError, "arctic/laptop: frictionloss must be a finite number"),
    ({"rest_angle": 4.0}, ValueError, r"arctic/laptop: rest_angle must be in \[0.0, 3.141593\], got 4.0"),
    ({"rest_angle": "open"}, TypeError, "arctic/laptop: rest_angle must be a number"),
    ({"name": ""}, ValueError, "name must not be empty"),
])
def test_asset_rejects_bad_hinge_fields(laptop, changes, error, message):
    with pytest.raises(error, match=message):
        dataclasses.replace(laptop, **changes)


@pytest.mark.parametrize("mass", [0.0, -1.0, np.nan])
def test_asset_rejects_a_part_without_positive_mass(laptop, mass):
    with pytest.raises(ValueError, match="arctic/laptop: top mass must be"):
        dataclasses.replace(laptop, top=dataclasses.replace(laptop.top, mass=mass))


def test_asset_rejects_bad_parts(laptop):
    with pytest.raises(TypeError, match="arctic/laptop: base must be an ObjectAsset, got str"):
        dataclasses.replace(laptop, base="ycb/025_mug")
    with pytest.raises(ValueError, match="arctic/laptop: top com contains NaN"):
        dataclasses.replace(laptop, top=dataclasses.replace(laptop.top, com=np.array([0.0, np.nan, 0.0])))
    with pytest.raises(ValueError, match="arctic/laptop: base inertia must be symmetric positive definite"):
        dataclasses.replace(laptop, base=dataclasses.replace(laptop.base, inertia=-np.eye(3)))
    with pytest.raises(ValueError, match="arctic/laptop: top has no collision pieces"):
        dataclasses.replace(laptop, top=dataclasses.replace(laptop.top, collision=()))


# --- the generator and names --------------------------------------------------------------------


def test_generator_rejects_bad_seeds_and_kinds():
    with pytest.raises(ValueError, match="seed must be an integer >= 0, got -1"):
        procedural_articulated(-1)
    with pytest.raises(TypeError, match="seed must be an integer, got float"):
        procedural_articulated(1.5)
    with pytest.raises(ValueError, match=r"kind must be one of \('lid', 'hinged_box', 'door', 'lever'\), got 'drawer'"):
        procedural_articulated(0, kind="drawer")
    with pytest.raises(ValueError, match="malformed hinged object name 'hinged/door'"):
        load_articulated("hinged/door")
    with pytest.raises(TypeError, match="keywords only for a URDF path"):
        load_articulated("arctic/laptop", rest_angle=1.0)


# --- URDF files ---------------------------------------------------------------------------------

BOX_LINK = """<link name="{name}">
    <inertial><mass value="{mass}"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>
    <visual><geometry>{geometry}</geometry></visual>
  </link>"""
BOX = '<box size="0.2 0.1 0.05"/>'
HINGE = """<joint name="hinge" type="{type}">
    <parent link="base"/><child link="top"/><origin xyz="-0.1 0 0.05"/><axis xyz="0 -1 0"/>{limit}
  </joint>"""
LIMIT = '<limit lower="0" upper="3.14"/>'


def write_urdf(tmp_path, links=None, joints=None):
    """A URDF of ``links`` and ``joints`` (XML strings; default: a valid base + top + hinge)."""
    links = links or [BOX_LINK.format(name="base", mass=1.0, geometry=BOX),
                      BOX_LINK.format(name="top", mass=0.2, geometry=BOX)]
    joints = joints if joints is not None else [HINGE.format(type="revolute", limit=LIMIT)]
    path = tmp_path / "object.urdf"
    path.write_text(f'<?xml version="1.0"?>\n<robot name="object">\n  {"  ".join(links + joints)}\n</robot>\n')
    return path


def test_a_valid_two_part_urdf_loads(tmp_path):
    asset = from_urdf(write_urdf(tmp_path))
    assert asset.limits == (0.0, 3.14) and asset.base.mass == 1.0 and asset.top.mass == 0.2


def test_urdf_file_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="URDF file not found: .*nothing.urdf"):
        from_urdf(tmp_path / "nothing.urdf")


def test_urdf_with_three_links_and_a_fixed_joint(tmp_path):
    handle = BOX_LINK.format(name="handle", mass=0.05, geometry=BOX)
    fixed = '<joint name="weld" type="fixed"><parent link="top"/><child link="handle"/></joint>'
    links = [BOX_LINK.format(name="base", mass=1.0, geometry=BOX), BOX_LINK.format(name="top", mass=0.2, geometry=BOX),
             handle]
    path = write_urdf(tmp_path, links=links, joints=[HINGE.format(type="revolute", limit=LIMIT), fixed])
    with pytest.raises(ValueError, match=r"two links joined by one revolute joint; this URDF has 3 links \('base', "
                                         r"'top', 'handle'\) and joints 'hinge' \(revolute\), 'weld' \(fixed\); fixed "
                                         "joints are not merged"):
        from_urdf(path)


def test_urdf_with_one_link(tmp_path):
    path = write_urdf(tmp_path, links=[BOX_LINK.format(name="base", mass=1.0, geometry=BOX)], joints=[])
    with pytest.raises(ValueError, match=r"this URDF has 1 links \('base'\) and joints none"):
        from_urdf(path)


@pytest.mark.parametrize("kind", ["continuous", "prismatic"])
def test_urdf_joint_not_revolute(tmp_path, kind):
    with pytest.raises(ValueError, match=f"joint 'hinge' is {kind}; an articulated object needs a revolute joint"):
        from_urdf(write_urdf(tmp_path, joints=[HINGE.format(type=kind, limit=LIMIT)]))


def test_urdf_joint_without_limits(tmp_path):
    with pytest.raises(ValueError, match=r"joint 'hinge' has no <limit lower=\.\.\. upper=\.\.\.>"):
        from_urdf(write_urdf(tmp_path, joints=[HINGE.format(type="revolute", limit='<limit effort="1"/>')]))


def test_urdf_joint_with_lower_not_below_upper(tmp_path):
    limit = '<limit lower="1.5" upper="0.5"/>'
    with pytest.raises(ValueError, match="joint 'hinge': limit lower=1.5 must be below upper=0.5"):
        from_urdf(write_urdf(tmp_path, joints=[HINGE.format(type="revolute", limit=limit)]))


def test_urdf_link_with_zero_mass(tmp_path):
    links = [BOX_LINK.format(name="base", mass=1.0, geometry=BOX), BOX_LINK.format(name="top", mass=0.0, geometry=BOX)]
    with pytest.raises(ValueError, match=r"link 'top' has mass 0.0: both links need a positive <inertial><mass"):
        from_urdf(write_urdf(tmp_path, links=links))


def test_urdf_link_without_inertial(tmp_path):
    links = [BOX_LINK.format(name="base", mass=1.0, geometry=BOX), f'<link name="top"><visual><geometry>{BOX}'
             '</geometry></visual></link>']
    with pytest.raises(ValueError, match="link 'top' has mass None"):
        from_urdf(write_urdf(tmp_path, links=links))


def test_urdf_mesh_file_missing(tmp_path):
    trimesh.creation.box((0.2, 0.1, 0.05)).export(tmp_path / "base.stl")
    links = [BOX_LINK.format(name="base", mass=1.0, geometry='<mesh filename="base.stl"/>'),
             BOX_LINK.format(name="top", mass=0.2, geometry='<mesh filename="meshes/lid.stl"/>')]
    with pytest.raises(FileNotFoundError, match="link 'top': mesh file not found: meshes/lid.stl"):
        from_urdf(write_urdf(tmp_path, links=links))


def test_urdf_link_without_geometry(tmp_path):
    links = [BOX_LINK.format(name="base", mass=1.0, geometry=BOX),
             '<link name="top"><inertial><mass value="0.2"/></inertial></link>']
    with pytest.raises(ValueError, match="link 'top' has no <visual> or <collision> geometry"):
        from_urdf(write_urdf(tmp_path, links=links))


def test_urdf_dynamics_not_a_number(tmp_path):
    joint = HINGE.format(type="revolute", limit=LIMIT + '<dynamics damping="stiff"/>')
    with pytest.raises(ValueError, match=r"joint 'hinge' <dynamics damping> must be a number, got 'stiff'"):
        from_urdf(write_urdf(tmp_path, joints=[joint]))
