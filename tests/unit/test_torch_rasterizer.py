"""The CPU splat rasterizers (the torch one, and the numba one with its hand-written backward)
against a brute-force per-pixel reference written here (numpy, float64, every Gaussian at every
pixel, covariances from scipy's rotations), and their backward against finite differences
(torch.autograd.gradcheck); on a machine with CUDA and gsplat, gsplat against the torch one."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from services.splatter import numba_rasterizer, torch_rasterizer
from services.splatter.backends import gsplat_available, gsplat_render
from services.splatter.gaussians import SH_C0, Gaussians
from services.splatter.torch_rasterizer import Camera, render

RENDERERS = pytest.mark.parametrize(
    "render", [torch_rasterizer.render, numba_rasterizer.render], ids=["torch", "numba"]
)

WIDTH, HEIGHT = 40, 28  # not a multiple of the 16 px tile
FX = FY = 30.0


def scene(n: int, seed: int = 0, dtype=torch.float64) -> tuple[Gaussians, Camera]:
    rng = np.random.default_rng(seed)
    means = np.column_stack([rng.uniform(-0.8, 0.8, n), rng.uniform(-0.6, 0.6, n), rng.uniform(1.5, 4.0, n)])
    g = Gaussians(
        means=torch.tensor(means, dtype=dtype),
        log_scales=torch.tensor(np.log(rng.uniform(0.03, 0.2, (n, 3))), dtype=dtype),
        quaternions=torch.tensor(rng.normal(size=(n, 4)), dtype=dtype),
        opacity_logits=torch.tensor(rng.uniform(-1.0, 1.0, n), dtype=dtype),
        sh_dc=torch.tensor(rng.uniform(-1.5, 1.5, (n, 3)), dtype=dtype),
    )
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("xyz", [0.05, -0.1, 0.02]).as_matrix()
    pose[:3, 3] = [0.05, -0.02, 0.1]
    camera = Camera(torch.tensor(pose, dtype=dtype), FX, FY, WIDTH / 2, HEIGHT / 2, WIDTH, HEIGHT)
    return g, camera


def brute_force(g: Gaussians, camera: Camera, background) -> tuple[np.ndarray, np.ndarray]:
    """Every pixel blends every Gaussian in front of the camera by depth: 3DGS's rules, no tiles."""
    pose = camera.camera_from_world.detach().numpy()
    means = g.means.detach().numpy() @ pose[:3, :3].T + pose[:3, 3]
    quaternions = g.quaternions.detach().numpy()
    rotations = Rotation.from_quat(quaternions[:, [1, 2, 3, 0]]).as_matrix()  # scipy: x, y, z, w
    scales = np.exp(g.log_scales.detach().numpy())
    opacity = 1 / (1 + np.exp(-g.opacity_logits.detach().numpy()))
    colour = np.clip(0.5 + SH_C0 * g.sh_dc.detach().numpy(), 0, 1)
    rgb, depth = np.zeros((HEIGHT, WIDTH, 3)), np.zeros((HEIGHT, WIDTH))
    splats = []
    for i in np.argsort(means[:, 2]):
        x, y, z = means[i]
        if z <= 0.05:
            continue
        sigma = pose[:3, :3] @ rotations[i] @ np.diag(scales[i] ** 2) @ rotations[i].T @ pose[:3, :3].T
        jacobian = np.array([[FX / z, 0, -FX * x / z**2], [0, FY / z, -FY * y / z**2]])
        cov2 = jacobian @ sigma @ jacobian.T + 0.3 * np.eye(2)
        splats.append((np.array([FX * x / z + camera.cx, FY * y / z + camera.cy]), np.linalg.inv(cov2), i, z))
    for row in range(HEIGHT):
        for col in range(WIDTH):
            transmittance, pixel = 1.0, np.array([col, row], float)  # OpenCV: centres on integers
            for centre, conic, i, z in splats:
                d = pixel - centre
                power = -0.5 * d @ conic @ d
                alpha = min(0.99, opacity[i] * np.exp(power))
                if alpha < 1 / 255:
                    continue
                if transmittance * (1 - alpha) < 1e-4:
                    break
                rgb[row, col] += colour[i] * alpha * transmittance
                depth[row, col] += z * alpha * transmittance
                transmittance *= 1 - alpha
            rgb[row, col] += transmittance * np.asarray(background)
    return rgb, depth


@RENDERERS
def test_the_tiled_renderer_matches_a_brute_force_reference(render):
    g, camera = scene(60)
    out = render(g, camera, background=(0.2, 0.3, 0.4))
    rgb, depth = brute_force(g, camera, (0.2, 0.3, 0.4))
    assert out.rgb.shape == (HEIGHT, WIDTH, 3)
    np.testing.assert_allclose(out.rgb.detach().numpy(), rgb, atol=1e-9)  # tails beyond 3 sigma are under 1/255
    np.testing.assert_allclose(out.depth.detach().numpy(), depth, atol=1e-9)
    assert (out.alpha > 0.5).float().mean() > 0.15  # the scene covers the picture: the check is not of a blank


@RENDERERS
def test_opaque_front_gaussians_hide_the_ones_behind(render):
    g, camera = scene(2)
    with torch.no_grad():
        g.means[:] = torch.tensor([[0.0, 0.0, 2.0], [0.0, 0.0, 3.0]], dtype=torch.float64)
        g.log_scales[:] = np.log(0.5)
        g.opacity_logits[:] = 10.0  # clamped to 0.99
        g.sh_dc[0], g.sh_dc[1] = (1 - 0.5) / SH_C0, (0 - 0.5) / SH_C0  # white in front of black
    camera.camera_from_world = torch.eye(4, dtype=torch.float64)
    centre = render(g, camera).rgb[HEIGHT // 2, WIDTH // 2]
    np.testing.assert_allclose(centre.detach().numpy(), [0.99] * 3, atol=1e-6)


@RENDERERS
@pytest.mark.parametrize("name", ["means", "log_scales", "quaternions", "opacity_logits", "sh_dc"])
def test_gradients_are_the_forward_models_derivatives(name, render):
    g, camera = scene(6, seed=3)
    camera.width, camera.height = 20, 18  # small: finite differences render it many times

    def loss(parameter):
        fields = {k: getattr(g, k) for k in ("means", "log_scales", "quaternions", "opacity_logits", "sh_dc")}
        fields[name] = parameter
        out = render(Gaussians(**fields), camera, background=(0.1, 0.2, 0.3))
        weights = torch.linspace(0.5, 1.5, out.rgb.numel(), dtype=torch.float64).reshape(out.rgb.shape)
        return (out.rgb * weights).sum() + 0.1 * out.depth.sum() + 0.3 * out.alpha.sum()

    parameter = getattr(g, name).detach().clone().requires_grad_(True)
    assert torch.autograd.gradcheck(loss, (parameter,), eps=1e-6, atol=1e-5, rtol=1e-4)


@pytest.mark.skipif(
    gsplat_available() is not None,
    reason="gsplat needs CUDA and the gsplat package (pip install .[gsplat]): checked on a GPU machine only",
)
def test_gsplat_and_the_torch_rasterizer_agree_on_cuda():
    g, camera = scene(60, dtype=torch.float32)
    g = Gaussians(*(p.cuda() for p in g.parameters()))
    camera.camera_from_world = camera.camera_from_world.cuda()
    ours, theirs = render(g, camera, background=(0.2, 0.3, 0.4)), gsplat_render(g, camera, background=(0.2, 0.3, 0.4))
    np.testing.assert_allclose(theirs.rgb.cpu().numpy(), ours.rgb.cpu().numpy(), atol=5e-3)
    np.testing.assert_allclose(theirs.alpha.cpu().numpy(), ours.alpha.cpu().numpy(), atol=5e-3)
    np.testing.assert_allclose(theirs.depth.cpu().numpy(), ours.depth.cpu().numpy(), atol=2e-2)
