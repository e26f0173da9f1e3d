"""
The generated URDF against the model, read by independent consumers (urdfdom, Pinocchio).

urdfdom's ``check_urdf`` (liburdfdom-tools) must accept the URDF; Pinocchio loads it and, at the
joint positions of :func:`robot_joint_positions`, must find the platform frame at the setpoint
pose, each ``J_tip`` at B_i, and each body's mass, CoM and inertia in world axes equal to the
model's, to 1e-9.
"""

import shutil
import subprocess

import numpy as np
import pinocchio as pin
import pytest

from stewart_dynamics.model.dynamics import _platform_com_and_inertia, piston_inertia
from stewart_dynamics.model.kinematics import (
    bryan_quaternions,
    inverse_kinematics,
    leg_frames,
    quaternion_to_rotation,
)
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.model.urdf import (
    robot_description,
    robot_joint_names,
    robot_joint_positions,
    u_joint_limits,
)

TOL = 1e-9


def _hidden_style() -> PlatformParameters:
    """Return a machine unlike the default: non-coplanar anchors, CoM offset, own names, k = 0."""
    rng = np.random.default_rng(1919)
    A = PlatformParameters.default().base_anchors * 0.8
    A = A + np.c_[np.zeros((6, 2)), rng.uniform(-0.03, 0.03, 6)]
    b = PlatformParameters.default().platform_anchors * 1.1
    b = b + np.c_[np.zeros((6, 2)), rng.uniform(-0.02, 0.02, 6)]
    return PlatformParameters.default().replace(
        base_anchors=A,
        platform_anchors=b,
        platform_com=[0.01, -0.02, 0.05],
        platform_inertia=[0.2, 0.3, 0.4],
        cylinder_com=0.2,
        piston_com=0.15,
        piston_inertia_length_coeff=0.0,
        base_frame='world_base',
        platform_frame='top_plate',
        joint_names=[f'act{i}' for i in range(6)],
        home_position=[0.02, 0.0, 0.6],
        base_joint_axes=np.tile([0.1, 0.05, 1.0], 6),
    )


MACHINES = {'default': PlatformParameters.default(), 'hidden_style': _hidden_style()}


def _urdf(params):
    return robot_description(params, (0.45, 1.2), np.radians(50.0), 2000.0, 0.5)


def _poses(params, n=7):
    rng = np.random.default_rng(7)
    p = params.home_position + rng.uniform(-0.05, 0.05, (n, 3))
    q = bryan_quaternions(*(params.home_orientation + rng.uniform(-0.2, 0.2, (n, 3))).T)
    return p, q


@pytest.mark.parametrize('name', sorted(MACHINES))
def test_check_urdf_accepts_it(name, tmp_path):
    exe = shutil.which('check_urdf')
    assert exe, 'check_urdf missing: apt-get install liburdfdom-tools (.ci/run does)'
    path = tmp_path / 'machine.urdf'
    path.write_text(_urdf(MACHINES[name]))
    out = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'Successfully Parsed XML' in out.stdout


@pytest.mark.parametrize('name', sorted(MACHINES))
def test_pinocchio_finds_the_model_pose_and_inertias(name):
    params = MACHINES[name]
    model = pin.buildModelFromXML(_urdf(params))
    data = model.createData()
    names = robot_joint_names(params)
    assert model.nq == len(names) == 24
    p, q = _poses(params)
    Q = robot_joint_positions(params, p, q)
    R = quaternion_to_rotation(q)
    r_b, lengths, n = inverse_kinematics(params.base_anchors, params.platform_anchors, p, R)
    R_bi, _, _ = leg_frames(n)
    I2 = piston_inertia(params, lengths)
    r_G, _ = _platform_com_and_inertia(params, R)
    for k in range(len(p)):
        qv = np.zeros(model.nq)
        for j, value in zip(names, Q[k]):
            qv[model.idx_qs[model.getJointId(j)]] = value
        pin.forwardKinematics(model, data, qv)
        pin.updateFramePlacements(model, data)

        def placement(frame):
            return data.oMf[model.getFrameId(frame)]

        top = placement(params.platform_frame)
        np.testing.assert_allclose(top.translation, p[k], rtol=0, atol=TOL)
        np.testing.assert_allclose(top.rotation, R[k], rtol=0, atol=TOL)

        def body(joint):
            jid = model.getJointId(joint)
            return data.oMi[jid].act(model.inertias[jid])

        plat = body(f'{params.platform_frame}_gamma')
        assert abs(plat.mass - params.platform_mass) <= TOL
        np.testing.assert_allclose(plat.lever, p[k] + r_G[k], rtol=0, atol=TOL)
        I_G = R[k] @ np.diag(params.platform_inertia) @ R[k].T
        np.testing.assert_allclose(plat.inertia, I_G, rtol=0, atol=TOL)
        for i, J in enumerate(params.joint_names):
            B_i = p[k] + r_b[k, i]
            np.testing.assert_allclose(placement(f'{J}_tip').translation, B_i, rtol=0, atol=TOL)
            np.testing.assert_allclose(placement(f'{J}_cylinder').rotation, R_bi[k, i],
                                       rtol=0, atol=TOL)
            cyl = body(f'{J}_u_gamma')
            assert abs(cyl.mass - params.cylinder_mass) <= TOL
            A_i = params.base_anchors[i]
            np.testing.assert_allclose(cyl.lever, A_i + params.cylinder_com * n[k, i],
                                       rtol=0, atol=TOL)
            np.testing.assert_allclose(
                cyl.inertia, R_bi[k, i] @ np.diag(params.cylinder_inertia) @ R_bi[k, i].T,
                rtol=0, atol=TOL)
            pis = body(J)
            assert abs(pis.mass - params.piston_mass) <= TOL
            np.testing.assert_allclose(pis.lever, B_i - params.piston_com * n[k, i],
                                       rtol=0, atol=TOL)
            # The URDF has the piston inertia at l0; the model's grows by k (l - l0)^2.
            I_urdf = np.array(params.piston_inertia)
            grow = I2[k, i] - I_urdf
            if params.piston_inertia_length_coeff == 0.0:
                assert np.all(grow == 0.0)
            np.testing.assert_allclose(
                pis.inertia, R_bi[k, i] @ np.diag(I2[k, i] - grow) @ R_bi[k, i].T,
                rtol=0, atol=TOL)
            assert body(f'{J}_u_beta').mass == 0.0


def test_joint_limits_are_the_parameter_files():
    params = MACHINES['default']
    model = pin.buildModelFromXML(_urdf(params))
    for J in params.joint_names:
        i = model.idx_qs[model.getJointId(J)]
        assert (model.lowerPositionLimit[i], model.upperPositionLimit[i]) == (0.45, 1.2)
        assert model.effortLimit[model.idx_vs[model.getJointId(J)]] == 2000.0


def test_u_joint_box_contains_the_cone():
    """Every leg direction within the cone about a_i lies in the URDF's box of the U joint."""
    rng = np.random.default_rng(3)
    for axis in ([0.0, 0.0, 1.0], [0.3, 0.2, 0.9], [0.0, 0.8, 0.6]):
        a = np.asarray(axis) / np.linalg.norm(axis)
        max_angle = 0.6
        (b_lo, b_hi), (g_lo, g_hi) = u_joint_limits(a, max_angle)
        v = rng.normal(size=(5000, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        inside = v[np.arccos(np.clip(v @ a, -1, 1)) <= max_angle]
        assert len(inside) > 50
        beta = np.arctan2(-inside[:, 2], inside[:, 0])
        gamma = np.arcsin(inside[:, 1])
        assert np.all((gamma >= g_lo - 1e-12) & (gamma <= g_hi + 1e-12))
        if b_hi - b_lo < 2 * np.pi:
            assert np.all((beta >= b_lo - 1e-12) & (beta <= b_hi + 1e-12))


def test_transmission_is_one_over_r():
    import xml.etree.ElementTree as ET

    from stewart_dynamics.model.drive import transmission_ratio

    params = MACHINES['default']
    root = ET.fromstring(_urdf(params))
    r = transmission_ratio(params.actuator_screw_lead, params.actuator_gear_ratio)
    tr = root.findall('./ros2_control/transmission')
    assert len(tr) == 6
    assert float(tr[0].find('./joint/mechanical_reduction').text) == 1.0 / r
    assert tr[0].find('./actuator').get('name') == params.actuator_joint_names[0]
    joints = root.findall('./ros2_control/joint')
    assert [j.get('name') for j in joints] == list(params.joint_names)
    assert [c.get('name') for c in joints[0].findall('command_interface')] == [
        'position', 'effort']
    assert [c.get('name') for c in joints[0].findall('state_interface')] == [
        'position', 'velocity']
