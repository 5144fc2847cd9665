"""Converts the project's glTF binary models (one mesh, positions + normals) to binary PLY.

A small parser rather than a glTF library: the models are plain trimesh exports (see shared
assets README), and Mitsuba reads PLY with per-vertex normals directly.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

_GLB_MAGIC = b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_COMPONENT = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
_WIDTH = {"SCALAR": 1, "VEC3": 3}


class ModelError(Exception):
    """A model the reference cannot use; the message names the file and the problem."""


def _accessor(file: Path, gltf: dict, binary: bytes, index: int) -> np.ndarray:
    try:
        accessor = gltf["accessors"][index]
        view = gltf["bufferViews"][accessor["bufferView"]]
        dtype = _COMPONENT[accessor["componentType"]]
        width = _WIDTH[accessor["type"]]
    except (KeyError, IndexError, TypeError) as error:
        raise ModelError(f"{file}: accessor {index} is not a plain scalar/vec3 array") from error
    if "byteStride" in view and view["byteStride"] != width * np.dtype(dtype).itemsize:
        raise ModelError(f"{file}: interleaved buffer views are not supported")
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    count = accessor["count"] * width
    end = start + count * np.dtype(dtype).itemsize
    if end > len(binary):
        raise ModelError(f"{file}: accessor {index} runs past the end of the binary chunk")
    return np.frombuffer(binary, dtype=dtype, count=count, offset=start).reshape(-1, width)


def read_glb(file: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns (positions Nx3 f32, normals Nx3 f32, triangles Mx3 u32) of the only mesh."""
    try:
        data = file.read_bytes()
    except OSError as error:
        raise ModelError(f"{file}: {error.strerror}") from error
    if len(data) < 20 or data[:4] != _GLB_MAGIC:
        raise ModelError(f"{file}: not a binary glTF (.glb) file")
    gltf, binary = None, b""
    offset = 12
    while offset + 8 <= len(data):
        length, kind = struct.unpack_from("<II", data, offset)
        chunk = data[offset + 8 : offset + 8 + length]
        if kind == _CHUNK_JSON:
            gltf = json.loads(chunk)
        elif kind == _CHUNK_BIN:
            binary = chunk
        offset += 8 + length
    if gltf is None:
        raise ModelError(f"{file}: no JSON chunk")
    meshes = gltf.get("meshes", [])
    if len(meshes) != 1 or len(meshes[0].get("primitives", [])) != 1:
        raise ModelError(f"{file}: expected exactly one mesh with one primitive")
    for node in gltf.get("nodes", []):
        if any(key in node for key in ("matrix", "translation", "rotation", "scale")):
            raise ModelError(f"{file}: node transforms are not supported")
    primitive = meshes[0]["primitives"][0]
    if primitive.get("mode", 4) != 4:
        raise ModelError(f"{file}: only triangle lists are supported")
    attributes = primitive.get("attributes", {})
    if "POSITION" not in attributes or "NORMAL" not in attributes or "indices" not in primitive:
        raise ModelError(f"{file}: the mesh needs POSITION, NORMAL and indices")
    positions = _accessor(file, gltf, binary, attributes["POSITION"]).astype(np.float32)
    normals = _accessor(file, gltf, binary, attributes["NORMAL"]).astype(np.float32)
    triangles = _accessor(file, gltf, binary, primitive["indices"]).astype(np.uint32)
    triangles = triangles.reshape(-1, 3)
    if len(normals) != len(positions) or (triangles.size and triangles.max() >= len(positions)):
        raise ModelError(f"{file}: inconsistent vertex or index counts")
    return positions, normals, triangles


def write_ply(file: Path, positions: np.ndarray, normals: np.ndarray, triangles: np.ndarray):
    """Binary little-endian PLY with per-vertex positions and normals, as Mitsuba reads it."""
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(positions)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {len(triangles)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    vertices = np.hstack([positions, normals]).astype("<f4")
    faces = np.zeros(len(triangles), dtype=[("n", "u1"), ("i", "<i4", 3)])
    faces["n"] = 3
    faces["i"] = triangles
    with open(file, "wb") as out:
        out.write(header.encode("ascii"))
        out.write(vertices.tobytes())
        out.write(faces.tobytes())


def glb_to_ply(glb: Path, ply: Path):
    write_ply(ply, *read_glb(glb))
