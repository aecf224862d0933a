"""User meshes through from_mesh / load_object: repair, decimation, decomposition, errors."""


import mujoco
import numpy as np
import pytest
import trimesh

from hoi_gym.objects import ConvexPart, cache_dir, from_mesh, load_object, mesh_import, shapes
from hoi_gym.sim.objects import add_object
from object_checks import assert_object_frame, coverage


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HOI_GYM_CACHE", str(tmp_path / "cache"))


def l_shape() -> trimesh.Trimesh:
    """Concave L in the xy plane: arms 100 x 30 mm, 30 mm thick; volume 153 cm^3."""
    arm_x = shapes.box((0.1, 0.03, 0.03)).translated((0.05, 0.015, 0.015))
    arm_y = shapes.box((0.03, 0.1, 0.03)).translated((0.015, 0.05, 0.015))
    return shapes.union(arm_x, arm_y).mesh


def unmerged(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The same surface with every face on its own three vertices (duplicates everywhere)."""
    return trimesh.Trimesh(mesh.vertices[mesh.faces].reshape(-1, 3), np.arange(3 * len(mesh.faces)).reshape(-1, 3),
                           process=False)


def test_annulus_obj_round_trip(tmp_path):
    ring = trimesh.creation.annulus(0.03, 0.05, 0.03, sections=64)
    path = tmp_path / "ring.obj"
    unmerged(ring).export(path)
    asset = from_mesh(path, density=700.0)
    np.testing.assert_allclose(asset.extents, (0.1, 0.1, 0.03), atol=1e-6)
    assert asset.metadata["volume"] == pytest.approx(ring.volume, rel=1e-6)
    assert asset.mass == pytest.approx(700.0 * ring.volume, rel=1e-6)
    assert asset.name == "mesh/ring" and asset.metadata["repair"] == "none"
    assert asset.metadata["decomposition"] == "coacd" and len(asset.collision) >= 4
    assert_object_frame(asset)
    recall, precision = coverage(asset)
    assert recall > 0.95 and precision > 0.9, (recall, precision)
    assert not shapes.contains(asset.collision, [[0, 0, 0.015]]).any()  # the hole stays open


def test_l_shape_stl_in_millimetres_with_given_mass(tmp_path, monkeypatch):
    path = tmp_path / "ell.stl"  # STL stores every triangle with its own vertices
    l_shape().apply_scale(1000).export(path)
    asset = load_object(str(path), scale=0.001, mass=0.2)
    np.testing.assert_allclose(asset.extents, (0.1, 0.1, 0.03), atol=1e-6)
    assert asset.mass == 0.2 and asset.metadata["volume"] == pytest.approx(153e-6, rel=1e-6)
    assert_object_frame(asset)
    assert 2 <= len(asset.collision) <= 6 and all(isinstance(p, ConvexPart) for p in asset.collision)
    recall, precision = coverage(asset)
    assert recall > 0.97 and precision > 0.97, (recall, precision)
    assert len(list((cache_dir() / "convex").glob("*.npz"))) == 1

    def no_coacd(*args, **kwargs):
        raise AssertionError("the decomposition should come from the disk cache")

    monkeypatch.setattr(mesh_import.coacd, "run_coacd", no_coacd)
    again = from_mesh(path, scale=0.001, mass=0.2)
    for p, q in zip(asset.collision, again.collision, strict=True):
        np.testing.assert_array_equal(p.vertices, q.vertices)


def test_glb_with_y_up(tmp_path):
    path = tmp_path / "ell.glb"
    y_up = l_shape().apply_transform(trimesh.geometry.align_vectors((0, 0, 1), (0, 1, 0)))
    y_up.export(path)
    asset = from_mesh(path, up="y")
    np.testing.assert_allclose(np.sort(asset.extents[:2]), (0.1, 0.1), atol=1e-6)
    assert asset.extents[2] == pytest.approx(0.03, abs=1e-6)


def test_convex_mesh_is_its_own_hull(tmp_path):
    path = tmp_path / "pebble.ply"
    trimesh.creation.icosphere(3, 0.03).apply_scale((1.0, 0.8, 0.5)).export(path)
    asset = from_mesh(path)
    assert asset.metadata["decomposition"] == "convex_hull" and len(asset.collision) == 1
    assert asset.mass == pytest.approx(mesh_import.DEFAULT_DENSITY * asset.metadata["volume"])


def test_small_hole_is_filled(tmp_path):
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    path = tmp_path / "open_box.obj"
    trimesh.Trimesh(box.vertices, box.faces[1:], process=False).export(path)  # one triangle missing
    asset = from_mesh(path)
    assert asset.metadata["repair"] == "filled_holes" and asset.visual.is_volume
    assert asset.metadata["volume"] == pytest.approx(0.05 * 0.04 * 0.03, rel=1e-6)


def test_large_hole_falls_back_to_a_voxel_remesh(tmp_path):
    """A scan-like crack (about 7 mm, within VOXEL_CLOSING voxels) that fill_holes cannot close."""
    mesh = l_shape().subdivide_to_size(0.002)
    hole = np.linalg.norm(mesh.triangles_center - (0.05, 0.0, 0.015), axis=1) < 0.003
    path = tmp_path / "holed.obj"
    trimesh.Trimesh(mesh.vertices, mesh.faces[~hole], process=False).export(path)
    asset = from_mesh(path)
    assert asset.metadata["repair"] == "voxel_remesh" and asset.visual.is_volume
    assert asset.metadata["volume"] == pytest.approx(153e-6, rel=0.1)
    np.testing.assert_allclose(asset.extents, (0.1, 0.1, 0.03), atol=0.002)
    assert not asset.visual.contains([[0.07, 0.07, 0.015]]).any()  # still an L, not its hull


def test_open_sheet_falls_back_to_its_hull(tmp_path):
    """An open hemisphere encloses nothing even after voxel closing: the hull is all there is."""
    bowl = trimesh.creation.icosphere(3, 0.05).slice_plane((0, 0, 0), (0, 0, -1))
    path = tmp_path / "sheet.obj"
    bowl.export(path)
    asset = from_mesh(path)
    assert asset.metadata["repair"] == "convex_hull" and asset.visual.is_volume


def test_many_faces_load_with_a_light_simulation_copy_and_a_cached_decomposition(tmp_path, monkeypatch):
    """Load times are a benchmark (benchmarks/object_loading.py); here: the work done."""
    torus = trimesh.creation.torus(0.05, 0.015, major_sections=400, minor_sections=200)  # 160,000 faces
    path = tmp_path / "torus.ply"
    torus.export(path)
    decomposed = []  # the faces of each mesh CoACD is run on (the real CoACD)
    run_coacd = mesh_import.coacd.run_coacd
    monkeypatch.setattr(mesh_import.coacd, "run_coacd",
                        lambda mesh, **kw: decomposed.append(len(mesh.indices)) or run_coacd(mesh, **kw))
    asset = from_mesh(path)
    assert len(asset.visual.faces) == len(torus.faces)  # full resolution kept for metrics
    assert len(asset.sim_visual.faces) <= mesh_import.SIM_FACES
    assert asset.metadata["decomposition"] == "coacd" and len(decomposed) == 1
    assert 0 < decomposed[0] <= mesh_import.DECOMPOSE_FACES  # CoACD sees the coarse copy only
    np.testing.assert_allclose(asset.sim_visual.bounds, asset.visual.bounds, atol=1e-3)  # same frame
    recall, precision = coverage(asset)
    assert recall > 0.9 and precision > 0.9, (recall, precision)
    again = from_mesh(path)
    assert len(decomposed) == 1  # the second load reads the decomposition from the cache
    assert len(again.collision) == len(asset.collision)

    spec = mujoco.MjSpec()
    add_object(spec, asset, "torus")
    model = spec.compile()
    assert model.mesh("torus_visual").facenum[0] == len(asset.sim_visual.faces)


# --- bad input -------------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        from_mesh(tmp_path / "nope.obj")
    with pytest.raises(FileNotFoundError):
        load_object(str(tmp_path / "nope.stl"))


@pytest.mark.parametrize(("name", "content", "message"), [
    ("garbage.stl", b"\x00\x01garbage, not an STL", "no triangles"),
    ("words.obj", b"hello\nthis is not a mesh\n", "no triangles"),
    ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
    ("empty.ply", b"", "cannot read"),
])
def test_unreadable_or_empty_file(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        from_mesh(path)


def test_flat_mesh_has_zero_volume(tmp_path):
    path = tmp_path / "sheet.obj"
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(ValueError, match="zero volume"):
        from_mesh(path)


@pytest.mark.parametrize(("size", "scale", "hint"), [(3.0, 1.0, "scale=0.1"), (150.0, 1.0, "scale=0.001"),
                                                     (0.001, 1.0, "scale=100"), (0.1, 100.0, "scale=1")])
def test_absurd_size_names_the_extent_and_suggests_scale(tmp_path, size, scale, hint):
    path = tmp_path / "cube.stl"
    trimesh.creation.box((size, size, size)).export(path)
    with pytest.raises(ValueError, match=rf"largest extent {size * scale:.4g} m.*`scale`.*{hint}\b"):
        from_mesh(path, scale=scale)


@pytest.mark.parametrize("kwargs", [dict(mass=0.0), dict(mass=-1.0), dict(density=0.0), dict(scale=-1.0),
                                    dict(up="w")])
def test_bad_parameters(tmp_path, kwargs):
    path = tmp_path / "cube.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        from_mesh(path, **kwargs)


def test_the_unseen_mesh_set_is_varied_and_loads_like_a_users_files(tmp_path):
    """hoi_gym.objects.unseen: at least 20 distinct watertight meshes of 1 to 30 cm at everyday
    masses, thin, non-convex and tiny ones among them, the same on every build, loaded through
    from_mesh from the files it writes."""
    from hoi_gym.objects.unseen import UNSEEN_MESHES, unseen_objects

    assert len(UNSEEN_MESHES) >= 20 and len({m.name for m in UNSEEN_MESHES}) == len(UNSEEN_MESHES)
    meshes = {m.name: m.build() for m in UNSEEN_MESHES}
    for entry in UNSEEN_MESHES:
        mesh = meshes[entry.name]
        assert mesh.is_volume and 0.01 <= mesh.extents.max() <= 0.3 + 1e-6, entry.name
        assert 0.005 <= entry.density * mesh.volume <= 1.0, entry.name  # 5 g to 1 kg
    largest = sorted(m.extents.max() for m in meshes.values())
    assert largest[0] == pytest.approx(0.01) and largest[-1] == pytest.approx(0.3)
    assert min(m.extents.min() for m in meshes.values()) == pytest.approx(0.002)  # the 2 mm plate
    assert sum(m.volume < 0.9 * m.convex_hull.volume for m in meshes.values()) >= 12  # handles, rings, channels
    assert {m.suffix for m in UNSEEN_MESHES} == {".obj", ".stl", ".ply", ".off"}
    pebble = next(m for m in UNSEEN_MESHES if m.name == "pebble")
    np.testing.assert_array_equal(pebble.build().vertices, meshes["pebble"].vertices)  # seeded
    (cube,) = unseen_objects(tmp_path, ["cube_1cm"])
    assert cube.name == "mesh/cube_1cm" and (tmp_path / "cube_1cm.ply").is_file()
    assert cube.mass == pytest.approx(7800.0 * 1e-6, rel=1e-6) and cube.metadata["repair"] == "none"
    with pytest.raises(ValueError, match=r"unknown unseen meshes \['teapot'\]"):
        unseen_objects(tmp_path, ["teapot"])
