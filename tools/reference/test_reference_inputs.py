"""Tests of the scene reader and the glb converter; they need numpy only, not Mitsuba.

python3 -m unittest discover -s tools/reference
"""

from __future__ import annotations

import struct
import sys
import tempfile
import unittest
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from glb import ModelError, read_glb, write_ply
from scene import SceneError, load_scene

REPO = Path(__file__).resolve().parents[2]
SPOT = REPO / "assets" / "spot.glb"


class SceneTest(unittest.TestCase):
    def scene(self, text: str):
        with tempfile.TemporaryDirectory() as tmp:
            file = Path(tmp) / "scene.toml"
            file.write_text(text)
            return load_scene(file)

    MINIMAL = (
        '[environment]\npath = "map.exr"\n'
        '[[object]]\npath = "m.glb"\n[object.material]\nbase_color = [1, 0.5, 0.25]\n'
    )

    def test_committed_scenes_load(self):
        scenes = sorted((REPO / "tests" / "reference").glob("*.toml"))
        self.assertGreaterEqual(len(scenes), 5)
        for file in scenes:
            scene = load_scene(file)
            self.assertEqual((scene.width, scene.height), (128, 128), file)
            self.assertTrue(scene.objects, file)

    def test_every_render_key_of_the_renderer_is_accepted(self):
        # The renderer's [render] table is `RenderDesc` in src/scene/file.rs; a scene file
        # the renderer reads must not be rejected here.
        import re

        from scene import _TABLE_KEYS

        source = (REPO / "src" / "scene" / "file.rs").read_text()
        body = source[source.index("pub struct RenderDesc") :]
        body = body[: body.index("\n}")]
        keys = set(re.findall(r"^\s+pub (\w+):", body, re.MULTILINE))
        self.assertGreater(len(keys), 10)
        self.assertEqual(keys - _TABLE_KEYS["render"], set())

    def test_defaults_follow_the_renderer(self):
        scene = self.scene(self.MINIMAL)
        self.assertIsNone(scene.ground)  # no [ground] table, no ground
        ground = self.scene(self.MINIMAL + "[ground]\n").ground
        self.assertEqual((ground.size, ground.height, ground.albedo), (20.0, 0.0, [0.5] * 3))
        self.assertEqual(scene.camera.position, [0.0, 0.6, 1.6])
        self.assertEqual((scene.width, scene.height), (256, 256))
        material = scene.objects[0].material
        self.assertEqual((material.roughness, material.metallic, material.specular), (1, 0, 1))
        self.assertIsNone(self.scene(self.MINIMAL + "[ground]\nenabled = false\n").ground)

    def test_paths_are_relative_to_the_scene_file(self):
        with tempfile.TemporaryDirectory() as tmp:
            file = Path(tmp) / "sub" / "scene.toml"
            file.parent.mkdir()
            file.write_text(self.MINIMAL.replace('"map.exr"', '"../maps/map.exr"'))
            self.assertEqual(
                load_scene(file).environment.path, Path(tmp).resolve() / "maps/map.exr"
            )

    def test_bad_input_is_an_error_naming_file_and_problem(self):
        cases = {
            self.MINIMAL + "[render]\nwidht = 3\n": "unknown key 'widht'",
            self.MINIMAL + "[lighting]\n": "unknown table [lighting]",
            self.MINIMAL.replace("[1, 0.5, 0.25]", "[1, 0.5]"): "three numbers",
            self.MINIMAL.replace('path = "map.exr"', "intensity = 2.0"): "needs 'path'",
            self.MINIMAL + "[ground]\nshadow_catcher = true\n": "shadow_catcher",
            '[environment]\npath = "m.exr"\n[[object]]\npath = "m.glb"\n': "object.material",
            "[environment\n": "scene.toml",
        }
        for text, message in cases.items():
            with self.assertRaises(SceneError, msg=text) as caught:
                self.scene(text)
            self.assertIn(message, str(caught.exception))
            self.assertIn("scene.toml", str(caught.exception))


class GlbTest(unittest.TestCase):
    @unittest.skipUnless(SPOT.is_file(), f"{SPOT} is absent")
    def test_spot_converts_with_its_normals(self):
        positions, normals, triangles = read_glb(SPOT)
        self.assertEqual(len(triangles), 5856)
        self.assertEqual(positions.shape, normals.shape)
        self.assertAlmostEqual(float(positions[:, 1].min()), 0.0, places=5)
        with tempfile.TemporaryDirectory() as tmp:
            ply = Path(tmp) / "spot.ply"
            write_ply(ply, positions, normals, triangles)
            data = ply.read_bytes()
        header_end = data.index(b"end_header\n") + len(b"end_header\n")
        self.assertIn(b"element vertex 3225", data[:header_end])
        # 6 floats a vertex, then a count byte and 3 ints a face.
        self.assertEqual(len(data) - header_end, len(positions) * 24 + len(triangles) * 13)

    def test_not_a_glb_is_an_error(self):
        with tempfile.TemporaryDirectory() as tmp:
            bad = Path(tmp) / "bad.glb"
            bad.write_bytes(b"glTF" + struct.pack("<II", 2, 12))
            with self.assertRaises(ModelError) as caught:
                read_glb(bad)
            self.assertIn("bad.glb", str(caught.exception))
            with self.assertRaises(ModelError):
                read_glb(Path(tmp) / "missing.glb")


if __name__ == "__main__":
    unittest.main()
