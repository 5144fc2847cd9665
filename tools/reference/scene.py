"""Reads a probelight scene file (TOML, see shared CONTRACT.md "Scene file") into plain data.

Keys and defaults follow the renderer's reader (src/scene/file.rs). Only what a
direct-lighting reference needs is kept; the [render] options that steer the real-time
approximation (lights, method, batch, glow, ...) are accepted and ignored, except the output
size. Unknown keys are an error, as in the renderer, so a typo cannot change a reference.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path


class SceneError(Exception):
    """A scene file that cannot be turned into a reference; the message names file and problem."""


@dataclass
class Environment:
    path: Path
    intensity: float
    rotation_deg: float


@dataclass
class Camera:
    position: list[float]
    target: list[float]
    up: list[float]
    fov_y_deg: float


@dataclass
class Material:
    base_color: list[float]
    roughness: float
    metallic: float
    # Weight of the dielectric (F0 = 0.04) specular layer; 0 is purely Lambertian.
    specular: float = 1.0


@dataclass
class SceneObject:
    path: Path
    translate: list[float]
    rotate_y_deg: float
    scale: float
    material: Material


@dataclass
class Ground:
    height: float
    size: float
    albedo: list[float]


@dataclass
class Scene:
    file: Path
    environment: Environment
    camera: Camera
    objects: list[SceneObject]
    ground: Ground | None
    width: int
    height: int


_TABLE_KEYS = {
    "environment": {"path", "intensity", "rotation_deg"},
    "camera": {"position", "target", "up", "fov_y_deg"},
    "object": {"path", "translate", "rotate_y_deg", "scale", "casts_shadow", "material"},
    "material": {"base_color", "roughness", "metallic", "specular"},
    "ground": {"enabled", "height", "size", "albedo", "shadow_catcher"},
    "render": {
        "width",
        "height",
        "lights",
        "method",
        "hemisphere",
        "batch",
        "shadow_res",
        "ssaa",
        "exposure",
        "glow",
        "shadows",
        "glow_strength",
        "glow_levels",
        "auto_exposure",
        "gbuffer",
        "merge_dim_lights",
        "shadow_maps",
        "shadow_lod",
        "shadow_culling",
        "geometry_lod",
        "back_face_culling",
        "coverage",
        "facet_shadows",
        "ssaa_shading",
        "shadow_filter",
        "shadow_bias",
        "vignette",
        "reflection",
    },
}


class _Reader:
    """Typed access to one table of the file, with errors that say where the problem is."""

    def __init__(self, file: Path, where: str, table: object):
        self.file, self.where = file, where
        if not isinstance(table, dict):
            self.fail(f"[{where}] must be a table")
        self.table = table
        allowed = _TABLE_KEYS[where.split(".")[-1].split("[")[0]]
        for key in table:
            if key not in allowed:
                self.fail(f"unknown key '{key}' in [{where}]")

    def fail(self, message: str):
        raise SceneError(f"{self.file}: {message}")

    def number(self, key: str, default: float | None = None) -> float:
        value = self.table.get(key, default)
        if value is None:
            self.fail(f"[{self.where}] needs '{key}'")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(f"[{self.where}] '{key}' must be a number, got {value!r}")
        return float(value)

    def vec3(self, key: str, default: list[float] | None = None) -> list[float]:
        value = self.table.get(key, default)
        if value is None:
            self.fail(f"[{self.where}] needs '{key}'")
        if (
            not isinstance(value, list)
            or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            self.fail(f"[{self.where}] '{key}' must be three numbers, got {value!r}")
        return [float(v) for v in value]

    def path(self, key: str) -> Path:
        value = self.table.get(key)
        if not isinstance(value, str):
            self.fail(f"[{self.where}] needs '{key}' as a string")
        return (self.file.parent / value).resolve()

    def boolean(self, key: str, default: bool) -> bool:
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            self.fail(f"[{self.where}] '{key}' must be true or false, got {value!r}")
        return value


def load_scene(file: Path) -> Scene:
    try:
        data = tomllib.loads(file.read_text())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise SceneError(f"{file}: {error}") from error
    for key in data:
        if key not in _TABLE_KEYS or key == "material":
            raise SceneError(f"{file}: unknown table [{key}]")

    env = _Reader(file, "environment", data.get("environment", {}))
    if "path" not in env.table:
        # The renderer's default is its embedded map, which has no file to hand to Mitsuba.
        env.fail("[environment] needs 'path' for a reference")
    environment = Environment(
        path=env.path("path"),
        intensity=env.number("intensity", 1.0),
        rotation_deg=env.number("rotation_deg", 0.0),
    )

    cam = _Reader(file, "camera", data.get("camera", {}))
    camera = Camera(
        position=cam.vec3("position", [0.0, 0.6, 1.6]),
        target=cam.vec3("target", [0.0, 0.35, 0.0]),
        up=cam.vec3("up", [0.0, 1.0, 0.0]),
        fov_y_deg=cam.number("fov_y_deg", 40.0),
    )

    objects = []
    for index, table in enumerate(data.get("object", [])):
        obj = _Reader(file, f"object[{index}]", table)
        if "material" not in table:
            # Without it the renderer uses the model's own materials, which this script does not
            # read (the project's models have none).
            obj.fail(f"[object[{index}]] needs an explicit [object.material] for a reference")
        if not obj.boolean("casts_shadow", True):
            obj.fail(f"[object[{index}]] casts_shadow = false has no direct-lighting reference")
        mat = _Reader(file, f"object[{index}].material", table["material"])
        objects.append(
            SceneObject(
                path=obj.path("path"),
                translate=obj.vec3("translate", [0.0, 0.0, 0.0]),
                rotate_y_deg=obj.number("rotate_y_deg", 0.0),
                scale=obj.number("scale", 1.0),
                material=Material(
                    base_color=mat.vec3("base_color", [0.8, 0.8, 0.8]),
                    roughness=mat.number("roughness", 1.0),
                    metallic=mat.number("metallic", 0.0),
                    specular=mat.number("specular", 1.0),
                ),
            )
        )
    if not objects:
        raise SceneError(f"{file}: a reference scene needs at least one [[object]]")

    ground = None
    gnd = _Reader(file, "ground", data.get("ground", {}))
    # As in the renderer: no [ground] table, no ground; with one, enabled unless it says false.
    if "ground" in data and gnd.boolean("enabled", True):
        if gnd.boolean("shadow_catcher", False):
            gnd.fail("[ground] shadow_catcher = true has no direct-lighting reference")
        ground = Ground(
            height=gnd.number("height", 0.0),
            size=gnd.number("size", 20.0),
            albedo=gnd.vec3("albedo", [0.5, 0.5, 0.5]),
        )

    render = _Reader(file, "render", data.get("render", {}))
    width, height = render.number("width", 256), render.number("height", 256)
    if width < 1 or height < 1 or not width.is_integer() or not height.is_integer():
        render.fail("[render] width and height must be positive integers")
    return Scene(file, environment, camera, objects, ground, int(width), int(height))
