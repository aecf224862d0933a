"""Wrist-camera point clouds: ray casting (no OpenGL) and rendered depth + segmentation agree on
the same state; only classed geoms give points; occluders hide what is behind them; casting only
the rays that can meet a classed geom gives the full cast's cloud."""

import mujoco
import numpy as np
import pytest

from hoi_gym.sim.pointcloud import (RayCastCamera, RenderedCamera, aabb_corners, body_geoms, box_pixels, focal_length,
                                    geom_classes, kinect_noise, pixel_rays)

from .conftest import CAN_POS

OBJECT, HAND = 1, 2


def classes(scene):
    m = scene.model
    cans, hand = [m.body("can").id, m.body("hidden_can").id], [scene.hand.palm_body, *scene.hand.link_bodies]
    return geom_classes(m, [cans, hand])


def test_pixel_rays_go_through_pixel_centres():
    # fovy 90: the focal length is half the image height; a 2 x 2 image's pixels sit at +-0.5 / f
    np.testing.assert_allclose(pixel_rays(90.0, 2, 2),
                               [[-0.5, 0.5, -1], [0.5, 0.5, -1], [-0.5, -0.5, -1], [0.5, -0.5, -1]])
    rays = pixel_rays(90.0, 3, 5)  # odd sizes: the centre pixel looks straight ahead
    np.testing.assert_allclose(rays[7], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(rays[0], [-0.4, 0.8, -1.0])  # f = 2.5: the top-left centre at (-1, 2) pixels


def full_cast(m, d, camera, cls, occluders, size):
    """The classed hits of every pixel's ray (pixels, geoms, camera-frame points), the groups set as
    RayCastCamera sets them."""
    cam = m.camera(camera).id
    rays = pixel_rays(m.cam_fovy[cam], size, size)
    unit = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    vec = np.empty_like(unit)
    np.matmul(unit, d.cam_xmat[cam].reshape(3, 3).T, out=vec)
    seen = cls > 0
    seen[occluders] = True
    groups = m.geom_group.copy()
    m.geom_group[:] = np.where(seen, 0, 5)
    geomid, dist = np.empty(len(vec), np.int32), np.empty(len(vec))
    try:
        mujoco.mj_multiRay(m, d, d.cam_xpos[cam], vec.ravel(), np.array([1, 0, 0, 0, 0, 0], np.uint8), 1, -1, geomid,
                           dist, None, len(vec), 10.0)
    finally:
        m.geom_group[:] = groups
    pixels = np.flatnonzero((geomid >= 0) & (cls[np.maximum(geomid, 0)] > 0))
    return pixels, geomid[pixels], unit[pixels] * dist[pixels, None]


def test_the_cloud_is_the_full_casts_bit_for_bit(scene):
    m, d, p = scene.model, scene.data, scene.panda
    cls = classes(scene)
    occluders = body_geoms(m, [m.body("table").id, *p.finger_bodies])
    camera = RayCastCamera(m, p.camera, 32, 32, cls, occluders)
    seen = {}
    for name in ("home", "hand at the lens", "turned away"):  # home: the can and the hand in view
        scene.reset()
        mujoco.mj_forward(m, d)
        if name == "hand at the lens":  # its boxes cross the camera plane
            d.qpos[scene.hand.qpos[:3]] = d.cam_xpos[p.camera]
        elif name == "turned away":
            d.qpos[p.arm_qpos[0]] += 1.5
        mujoco.mj_forward(m, d)
        cloud = camera(d)
        pixels, geoms, points = full_cast(m, d, p.camera, cls, occluders, 32)
        np.testing.assert_array_equal(cloud.pixels, pixels, err_msg=name)
        np.testing.assert_array_equal(cloud.geoms, geoms, err_msg=name)
        np.testing.assert_array_equal(cloud.points, points, err_msg=name)
        seen[name] = len(pixels)
    assert seen["home"] > 10 and seen["hand at the lens"] > 900 and seen["turned away"] < seen["home"]


def test_box_pixels_cover_where_a_box_projects():
    focal, size = focal_length(90.0, 32), 32  # 16 pixels
    box = aabb_corners([[0.1, 0.0, -1.0, 0.05, 0.05, 0.05]])  # a 10 cm cube 1 m ahead, right of the centre
    mask = box_pixels(box, focal, size, size).reshape(size, size)
    rays = pixel_rays(90.0, size, size).reshape(size, size, 3)
    # the pixels whose centre ray can meet the cube: slopes within the extents of its near and far faces
    near, far = np.array([0.05, 0.15]) / 0.95, np.array([0.05, 0.15]) / 1.05
    meets = ((rays[..., 0] >= far[0]) & (rays[..., 0] <= near[1]) & (np.abs(rays[..., 1]) <= 0.05 / 0.95))
    assert meets.any() and np.all(mask[meets])
    assert not mask[:, :size // 2].any() and mask.sum() < 0.1 * size * size  # only around where it projects
    across = aabb_corners([[0.0, 0.0, 0.0, 0.05, 0.05, 0.05]])  # around the lens: it can project anywhere
    assert box_pixels(across, focal, size, size).all()
    behind = aabb_corners([[0.0, 0.0, 1.0, 0.05, 0.05, 0.05]])
    assert not box_pixels(behind, focal, size, size).any()
    assert box_pixels(np.concatenate([box, behind]), focal, size, size).reshape(size, size)[meets].all()


def test_ray_cast_and_rendered_clouds_agree(scene):
    m, d, p = scene.model, scene.data, scene.panda
    occluders = body_geoms(m, [m.body("table").id, *p.finger_bodies])
    ray = RayCastCamera(m, p.camera, 96, 96, classes(scene), occluders)(d)
    with RenderedCamera(m, p.camera, 96, 96, classes(scene), occluders) as camera:
        rendered = camera(d)
    assert np.sum(ray.classes == OBJECT) > 50 and np.sum(ray.classes == HAND) > 50
    common, i, j = np.intersect1d(ray.pixels, rendered.pixels, return_indices=True)
    assert len(common) >= 0.98 * len(np.union1d(ray.pixels, rendered.pixels))  # silhouettes may differ by a pixel
    np.testing.assert_array_equal(ray.geoms[i], rendered.geoms[j])
    error = np.linalg.norm(ray.points[i] - rendered.points[j], axis=1)
    assert np.percentile(error, 95) < 5e-4 and error.max() < 3e-3


def test_only_classed_geoms_give_points_and_occluders_hide(scene):
    m, d, p = scene.model, scene.data, scene.panda
    cls, hidden = classes(scene), m.body("hidden_can").id
    table = body_geoms(m, [m.body("table").id])
    see_through = RayCastCamera(m, p.camera, 64, 64, cls)(d)
    occluded = RayCastCamera(m, p.camera, 64, 64, cls, occluders=table)(d)
    robot = np.isin(m.geom_bodyid, p.bodies)
    for cloud in (see_through, occluded):
        assert np.all(cls[cloud.geoms] > 0)
        assert not np.any(np.isin(cloud.geoms, table)) and not np.any(robot[cloud.geoms])
    assert np.sum(m.geom_bodyid[see_through.geoms] == hidden) > 5  # the can under the table, seen through it
    assert not np.any(m.geom_bodyid[occluded.geoms] == hidden)  # ... and hidden by it
    visible = m.geom_bodyid[see_through.geoms] != hidden
    np.testing.assert_array_equal(see_through.pixels[visible], occluded.pixels)


def test_points_lie_on_the_geoms_they_hit(scene):
    m, d, p = scene.model, scene.data, scene.panda
    cloud = RayCastCamera(m, p.camera, 64, 64, classes(scene), frame_body=0)(d)  # the world body: world coordinates
    on_can = cloud.classes == OBJECT
    can = cloud.points[on_can & (m.geom_bodyid[cloud.geoms] == m.body("can").id)]
    radius = np.linalg.norm(can[:, :2] - CAN_POS[:2], axis=1)  # the can's visual mesh: r 3.3 cm, 10.1 cm tall
    height = can[:, 2] - CAN_POS[2]
    assert len(can) > 20 and np.all(radius < 0.0335) and np.all((height > -1e-6) & (height < 0.1015))
    in_ee = RayCastCamera(m, p.camera, 64, 64, classes(scene), frame_body=p.hand_body)(d)
    hand_pos, hand_rot = d.xpos[p.hand_body], d.xmat[p.hand_body].reshape(3, 3)
    np.testing.assert_allclose(hand_pos + in_ee.points @ hand_rot.T, cloud.points, atol=1e-12)
    assert np.all(in_ee.points[:, 2] > 0.0)  # in front of the gripper, along its approach axis


def test_kinect_noise_grows_with_depth_along_the_ray():
    rng = np.random.default_rng(0)
    for depth, sigma in ((0.4, 0.0012), (1.4, 0.0031)):  # 0.0012 + 0.0019 (z - 0.4)^2
        ray = np.array([0.2, -0.1, -1.0])
        points = np.tile(depth * ray, (20000, 1))
        noisy = kinect_noise(points, rng)
        assert np.std(-noisy[:, 2] - depth) == pytest.approx(sigma, rel=0.05)
        # x and y: the ray's share of the depth noise plus 0.8 Kinect pixels (f 585) of lateral noise
        lateral = np.sqrt((0.2 * sigma) ** 2 + (0.8 * depth / 585) ** 2)
        assert np.std(noisy[:, 0]) == pytest.approx(lateral, rel=0.05)
    np.testing.assert_array_equal(kinect_noise(points, rng, scale=0.0), points)
