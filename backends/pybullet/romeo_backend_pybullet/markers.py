"""The profile's fiducials as textured quads that follow their link: drawn, never touched.

They are bodies of their own (no collision shape), moved onto their link just
before each render, so that physics never carries them and the camera always
sees them where the link is now.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from romeo_backend_pybullet.door_world import visual_mesh
from romeo_backend_pybullet.render_assets import cache_root
from romeo_sdk.geometry import T_to_pose


class Markers:
    def __init__(self, p, profile, mesh_files: bool) -> None:
        from romeo_sdk.imaging import write_png
        from romeo_sdk.perception.marker import BORDER, T_frame_marker, marker_image

        self.p = p
        self.bodies: list[tuple[int, str, np.ndarray]] = []
        self.textures: dict[int, str] = {}  # body -> its texture's image file
        for spec in profile.markers.values():
            png = cache_root() / f"marker-{spec.dictionary}-{spec.id}.png"
            if not png.is_file():
                write_png(png, marker_image(spec))
            h = spec.size / 2 * (1 + 2 * BORDER)
            # image top-left at (-h, +h): the marker frame of OpenCV's square (x right, y up, z out)
            quad = {"vertices": [[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], "indices": [0, 1, 2, 0, 2, 3],
                    "uvs": [[0, 0], [1, 0], [1, 1], [0, 1]], "normals": [[0, 0, 1]] * 4}
            body = p.createMultiBody(0, -1, visual_mesh(p, quad, mesh_files), [0, 0, -10])
            p.changeVisualShape(body, -1, textureUniqueId=p.loadTexture(str(png)), rgbaColor=[1, 1, 1, 1])
            self.bodies.append((body, spec.frame, T_frame_marker(spec)))
            self.textures[body] = str(png)

    def place(self, T_world_link: Callable[[str], np.ndarray]) -> None:
        """Each marker onto its link where the link is now."""
        for body, frame, T_fm in self.bodies:
            self.p.resetBasePositionAndOrientation(body, *T_to_pose(T_world_link(frame) @ T_fm))
