"""The 3D scene: the mechanism, the desired pose, the exaggerated error, trails and labels.

What it shows (everything below one root node, ``/world``):

* the base, six rails, six sliders, six links and the platform at the recorded pose ``x``,
  each mesh sent once and then moved by pose updates only (``position``/``wxyz``), grouped
  per frame in one atomic update; the bodies are posed by pus6's kinematics
  (:mod:`viewer.bodies`); the rails are drawn from their foot up to the highest slider
  position the run reaches plus :data:`RAIL_MARGIN` (not over the whole 2.8-m guide), and
  translucent (:data:`RAIL_OPACITY`), so that they never hide the platform;
* a translucent violet ghost of the platform at the desired pose ``x_d`` and the trail of
  the desired platform centre;
* the error at a readable scale (:class:`ErrorLayer`, one per run): an "exaggerated actual"
  platform at ``x_d + k (x - x_d)`` (translation and rotation; ``k`` from
  :class:`~viewer.overlay.ErrorScale`, adjustable in the panel), coloured by ``|e_p|``, the
  trail of its centre over the run (the error trail, magnified by the same ``k``), and an
  arrow of ``k (p - p_d)`` from 10 cm above the desired centre, drawn only when it is at
  least :data:`~viewer.overlay.ARROW_MIN_LENGTH` long;
* two labels beside the platform, outside it (time and errors; the scales), to the screen's
  right of it as the camera sees it (:func:`label_offset`), so that they never stand between
  the camera and the platform;
* a floor grid under the base.

A scene can live on ``server.scene`` (every client, the HTML export) or on one client's
``client.scene`` (per-tab playback). All of it is scene objects, so an HTML export keeps it.
:meth:`MechanismScene.recentre` shifts the root (the export keeps the platform in view so).
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager

import numpy as np
import viser
from viser import transforms

from pus6 import Mechanism
from pus6.model.rotations import matrix_from_euler_xyz

from .bodies import BODIES, MOVING, body_poses, static_poses
from .manifest import BodyMesh
from .overlay import ErrorScale, arrow_shown, error_colour, exaggerated_pose
from .recording import Sample

__all__ = [
    "ERROR_COLOUR",
    "ERROR_TRAIL_COLOUR",
    "GHOST_COLOUR",
    "INTERACTION_COLOUR",
    "INTERACTION_SCALE",
    "LAYERS",
    "ErrorLayer",
    "MechanismScene",
    "euler_wxyz",
    "label_offset",
    "rail_top",
    "trimmed_rail",
]

GHOST_COLOUR = (150, 80, 230)
GHOST_OPACITY = 0.35
ERROR_TRAIL_COLOUR = (30, 30, 30)
ERROR_COLOUR = (220, 30, 30)
#: Where the error arrow starts, above the desired platform centre (m), and where the labels
#: sit: beside the platform, beyond its rim (m), for a camera in front (an export); a tab puts
#: them to the right of the platform as its camera sees it (:func:`label_offset`).
ARROW_ORIGIN = np.array([0.0, 0.10, 0.0])
#: The interaction force on the child (docs/assistance.md): an arrow from the platform centre P,
#: this long per newton (m/N; 10 N is 5 cm), in this colour.
INTERACTION_SCALE = 0.005
INTERACTION_COLOUR = (20, 140, 60)
LABEL_OFFSET = np.array([0.24, 0.12, 0.0])
#: Camera offset from the platform centre for the first view (m), and the point below the
#: centre it looks at (m), so that platform, links and sliders are all in view.
OVERVIEW_OFFSET = np.array([0.55, 0.22, 0.75])
LOOK_BELOW = np.array([0.0, 0.12, 0.0])
#: Rail drawn beyond the highest slider position of the run (m).
RAIL_MARGIN = 0.08
#: Opacity of the rails: over a climbing run they rise far above the platform, and the front
#: rails (legs 1 and 2) stand between the front camera and the platform; translucent, they
#: never hide it.
RAIL_OPACITY = 0.4
ROOT = "/world"
#: Layers that can be shown or hidden, and whether each is shown at the start: the mechanism
#: (but its platform), the platform at the recorded pose (hidden by default: at errors of
#: micrometres it coincides with the desired ghost and would hide the exaggerated platform,
#: as an FEA post-processor draws the deformed shape, not the real one), the desired pose,
#: the exaggerated error.
LAYERS = {"mechanism": True, "actual platform": False, "desired": True, "exaggerated": True}

Atomic = Callable[[], AbstractContextManager]


def label_offset(camera: np.ndarray, look_at: np.ndarray) -> np.ndarray:
    """Where the labels sit from the platform centre (m) for a camera at ``camera`` looking at
    ``look_at`` (m): :data:`LABEL_OFFSET`'s distances, sideways to the screen's right (at right
    angles to the line of sight, so never in front of the platform) and up; for a camera
    looking straight down, towards world ``+x``."""
    forward = np.asarray(look_at, dtype=float) - np.asarray(camera, dtype=float)
    right = np.cross(forward, (0.0, 1.0, 0.0))
    norm = float(np.linalg.norm(right))
    right = right / norm if norm > 1e-9 * max(float(np.linalg.norm(forward)), 1e-12) else np.array([1.0, 0.0, 0.0])
    return LABEL_OFFSET[0] * right + np.array([0.0, LABEL_OFFSET[1], 0.0])


def rail_top(mechanism: Mechanism, poses: np.ndarray) -> float:
    """Height of the rails to draw above their points ``B_i`` (m): the highest slider position
    over ``poses`` (M, 6) plus :data:`RAIL_MARGIN`."""
    params = mechanism.params
    highest = max(
        float(np.max((mechanism.joint_positions(x)["sliders"] - params.rail_points) @ params.rail_axis)) for x in poses
    )
    return highest + RAIL_MARGIN


def trimmed_rail(mesh: BodyMesh, top: float) -> BodyMesh:
    """The rail mesh stretched or shrunk along its axis (local ``y``) so that it ends at ``top``
    (m above ``B_i``); its foot (the lowest vertex) stays where it is."""
    vertices = mesh.vertices.astype(float)
    low, high = vertices[:, 1].min(), vertices[:, 1].max()
    if top <= low:
        raise ValueError(f"rail top {top} m is below the rail's foot at {low} m")
    vertices[:, 1] = low + (vertices[:, 1] - low) * (top - low) / (high - low)
    return BodyMesh(mesh.body, vertices.astype(np.float32), mesh.faces, mesh.color)


def _add_mesh(
    scene: viser.SceneApi,
    name: str,
    mesh: BodyMesh,
    position: tuple[float, ...] | np.ndarray = (0.0, 0.0, 0.0),
    wxyz: tuple[float, ...] | np.ndarray = (1.0, 0.0, 0.0, 0.0),
    colour: tuple[int, int, int] | None = None,
    opacity: float | None = None,
) -> viser.MeshHandle:
    return scene.add_mesh_simple(
        name,
        mesh.vertices,
        mesh.faces,
        color=mesh.color if colour is None else colour,
        opacity=opacity,
        cast_shadow=False,
        receive_shadow=False,
        position=position,
        wxyz=wxyz,
    )


def _segments(points: np.ndarray) -> np.ndarray:
    points = np.asarray(points, dtype=np.float32)
    return np.stack([points[:-1], points[1:]], axis=1)


def euler_wxyz(angles: np.ndarray) -> np.ndarray:
    """Unit quaternion ``wxyz`` of the platform orientation ``R = Rx Ry Rz`` of Euler angles (3,) (rad)."""
    return transforms.SO3.from_matrix(matrix_from_euler_xyz(angles)).wxyz


class ErrorLayer:
    """One run's error at a readable scale: exaggerated platform, error trail, error arrow.

    Parameters
    ----------
    scene : viser.SceneApi
        Where to draw.
    name : str
        Scene-node prefix.
    platform : BodyMesh
        The platform mesh.
    colour : tuple of int, optional
        Fixed colour (runs compared side by side); default: coloured by the error.
    """

    def __init__(
        self, scene: viser.SceneApi, name: str, platform: BodyMesh, colour: tuple[int, int, int] | None = None
    ) -> None:
        self._colour = colour
        self._visible = True
        self.platform = _add_mesh(scene, f"{name}/platform", platform, colour=colour)
        self._trail = scene.add_line_segments(
            f"{name}/trail",
            np.zeros((1, 2, 3)),
            colour or ERROR_TRAIL_COLOUR,
            thickness=2.0,
            thickness_units="screen",
        )
        self._arrow = scene.add_arrows(
            f"{name}/arrow",
            np.zeros((1, 2, 3)),
            colour or ERROR_COLOUR,
            shaft_radius=0.0025,
            head_radius=0.007,
            head_length=0.018,
            visible=False,
        )

    def set_trail(self, desired: np.ndarray, actual: np.ndarray, k: float) -> None:
        """Draw the trail of the exaggerated centre ``p_d + k (p - p_d)`` over (M, 3) samples (m)."""
        if len(desired) >= 2:
            self._trail.points = _segments(desired + k * (actual - desired))

    def show(self, sample: Sample, scale: ErrorScale) -> None:
        """Place the exaggerated platform and the arrow for one sample."""
        k = scale.exaggeration
        pose = exaggerated_pose(sample.x, sample.x_d, k)
        error = sample.position_error
        norm = float(np.linalg.norm(error))
        self.platform.position = pose[:3]
        self.platform.wxyz = euler_wxyz(pose[3:])
        if self._colour is None:
            self.platform.color = error_colour(norm, scale.colour_limit)
        shown = self._visible and arrow_shown(norm, k)
        if shown:
            origin = sample.x_d[:3] + ARROW_ORIGIN
            self._arrow.points = np.array([[origin, origin + k * error]], dtype=np.float32)
        self._arrow.visible = shown

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole layer."""
        self._visible = visible
        self.platform.visible = self._trail.visible = visible
        if not visible:
            self._arrow.visible = False


class MechanismScene:
    """Builds the scene once, then shows one sample at a time.

    Parameters
    ----------
    scene : viser.SceneApi
        ``server.scene`` or ``client.scene``.
    atomic : callable
        Returns the context manager that groups one frame's updates (``server.atomic`` or
        ``client.atomic``).
    mechanism : pus6.Mechanism
        Poses the bodies (geometry of the run).
    meshes : dict of str to BodyMesh
        One mesh per body of :data:`viewer.bodies.BODIES`, in its body frame (m).
    scale : ErrorScale
        Scales of the error overlay.
    rail_height : float, optional
        Draw the rails up to this height above ``B_i`` (m) (:func:`rail_top`); default: the mesh as it is.
    colours : sequence of RGB tuples, optional
        Runs compared: the colours of the error layers of further runs (:meth:`show_others`).
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        atomic: Atomic,
        mechanism: Mechanism,
        meshes: dict[str, BodyMesh],
        scale: ErrorScale,
        rail_height: float | None = None,
        colours: tuple[tuple[int, int, int], ...] = (),
    ) -> None:
        self._scene = scene
        self._atomic = atomic
        self._mechanism = mechanism
        scene.set_up_direction("+y")
        scene.configure_environment_map(hdri=None)
        scene.configure_default_lights(cast_shadow=False)
        self._root = scene.add_frame(ROOT, show_axes=False)
        fixed = static_poses(mechanism)
        self._static = []
        for name in BODIES:
            if name not in MOVING:
                mesh = meshes[name]
                opacity = None
                if name.startswith("rail_"):
                    opacity = RAIL_OPACITY
                    if rail_height is not None:
                        mesh = trimmed_rail(mesh, rail_height)
                self._static.append(
                    _add_mesh(
                        scene, f"{ROOT}/mechanism/{name}", mesh, fixed.position[name], fixed.wxyz[name], opacity=opacity
                    )
                )
        floor = float(meshes["base"].vertices[:, 1].min())
        scene.add_grid(f"{ROOT}/floor", width=1.0, height=1.0, plane="xz", cell_size=0.1, position=(0.0, floor, 0.0))
        self._bodies = {name: _add_mesh(scene, f"{ROOT}/mechanism/{name}", meshes[name]) for name in MOVING}
        self._bodies["platform"].visible = LAYERS["actual platform"]
        self._ghost = _add_mesh(
            scene, f"{ROOT}/desired/platform", meshes["platform"], colour=GHOST_COLOUR, opacity=GHOST_OPACITY
        )
        self._desired_trail = scene.add_line_segments(
            f"{ROOT}/desired/trail", np.zeros((1, 2, 3)), GHOST_COLOUR, thickness=3.0, thickness_units="screen"
        )
        self.layers = [
            ErrorLayer(scene, f"{ROOT}/exaggerated/run{k + 1}", meshes["platform"], colour)
            for k, colour in enumerate(colours or (None,))
        ]
        self._labels = scene.add_frame(f"{ROOT}/labels", show_axes=False)
        self._readout = scene.add_label(f"{ROOT}/labels/readout", "", position=LABEL_OFFSET, anchor="bottom-left")
        self._legend = scene.add_label(
            f"{ROOT}/labels/legend", "", position=LABEL_OFFSET, anchor="top-left", font_screen_scale=0.8
        )
        self._interaction = scene.add_arrows(
            f"{ROOT}/interaction", np.zeros((1, 2, 3)), INTERACTION_COLOUR, shaft_radius=0.003, head_radius=0.008,
            head_length=0.02, visible=False,
        )
        self._trails: list[tuple[np.ndarray, np.ndarray]] = []
        self.scale = scale

    @property
    def scale(self) -> ErrorScale:
        """Scales of the error overlay; setting them updates the legend and the error trails."""
        return self._scale

    @scale.setter
    def scale(self, scale: ErrorScale) -> None:
        self._scale = scale
        self._legend.text = scale.legend()
        for layer, (desired, actual) in zip(self.layers, self._trails):
            layer.set_trail(desired, actual, scale.exaggeration)

    def recentre(self, offset: np.ndarray) -> None:
        """Shift the whole scene by ``offset`` (m)."""
        self._root.position = offset

    def set_trails(self, desired: np.ndarray, actuals: list[np.ndarray]) -> None:
        """Draw the desired trail and each run's error trail, from the desired (M, 3) and, per
        run, the actual (M, 3) platform centres at the same times (m)."""
        desired = np.asarray(desired, dtype=float)
        if len(desired) >= 2:
            self._desired_trail.points = _segments(desired)
        self._trails = [(desired, np.asarray(actual, dtype=float)) for actual in actuals]
        for layer, (d, a) in zip(self.layers, self._trails):
            layer.set_trail(d, a, self._scale.exaggeration)

    def set_visible(self, layer: str, visible: bool) -> None:
        """Show or hide one of :data:`LAYERS`."""
        if layer == "mechanism":
            for name, handle in (*((None, h) for h in self._static), *self._bodies.items()):
                if name != "platform":
                    handle.visible = visible
        elif layer == "actual platform":
            self._bodies["platform"].visible = visible
        elif layer == "desired":
            self._ghost.visible = self._desired_trail.visible = visible
        elif layer == "exaggerated":
            for error_layer in self.layers:
                error_layer.set_visible(visible)
        else:
            raise ValueError(f"unknown layer {layer!r}; expected one of {', '.join(LAYERS)}")

    @property
    def interaction_arrow(self):
        """The handle of the interaction-force arrow (:meth:`show_interaction`)."""
        return self._interaction

    def show_interaction(self, centre: np.ndarray, force: np.ndarray | None) -> None:
        """The interaction force on the child (N, world frame) as an arrow from the platform centre
        ``centre`` (m), :data:`INTERACTION_SCALE` long per newton; hidden for None (a run without the child)."""
        if force is None:
            self._interaction.visible = False
            return
        origin = np.asarray(centre, dtype=float)
        self._interaction.points = np.array([[origin, origin + INTERACTION_SCALE * np.asarray(force)]], dtype=np.float32)
        self._interaction.visible = True

    def place_labels(self, offset: np.ndarray) -> None:
        """Put the labels at ``offset`` (m) from the desired platform centre (:func:`label_offset`)."""
        self._readout.position = self._legend.position = np.asarray(offset, dtype=float)

    def set_readout(self, text: str) -> None:
        """The text of the label beside the platform."""
        self._readout.text = text

    def show(self, sample: Sample, others: tuple[Sample, ...] = ()) -> None:
        """Pose everything for one sample (and the error layers of the compared runs'
        samples ``others`` at the same time), in one atomic scene update."""
        poses = body_poses(self._mechanism, sample.x)
        with self._atomic():
            for name, handle in self._bodies.items():
                handle.position = poses.position[name]
                handle.wxyz = poses.wxyz[name]
            self._ghost.position = sample.x_d[:3]
            self._ghost.wxyz = euler_wxyz(sample.x_d[3:])
            self._labels.position = sample.x_d[:3]
            for layer, shown in zip(self.layers, (sample, *others)):
                layer.show(shown, self._scale)
