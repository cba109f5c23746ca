"""The robot description a viewer draws: ANYmal's URDF with its collision primitives
as visuals (its mesh visuals name ``package://`` files a viewer reading the MCAP cannot
fetch). Links, joints, frames and limits are the URDF's own."""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from functools import lru_cache

from pidexp.model.robot import find_urdf

LINK_RGBA = "0.32 0.32 0.35 1"
FOOT_RGBA = "0.08 0.08 0.08 1"
BASE_RGBA = "0.86 0.42 0.20 1"


@lru_cache(maxsize=1)
def viewer_urdf() -> str:
    """The URDF text with each link's visuals replaced by copies of its collisions."""
    root = ET.parse(find_urdf()).getroot()
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        name = link.get("name", "")
        rgba = (BASE_RGBA if name == "base" else FOOT_RGBA if name.endswith("FOOT")
                else LINK_RGBA)
        for i, collision in enumerate(link.findall("collision")):
            visual = ET.SubElement(link, "visual", {"name": f"{name}_visual_{i}"})
            for child in collision:
                visual.append(copy.deepcopy(child))
            material = ET.SubElement(visual, "material", {"name": f"{name}_material"})
            ET.SubElement(material, "color", {"rgba": rgba})
    return ET.tostring(root, encoding="unicode")
