"""Select a grasp on a real photo: pinch one red candy of smarties.png at three places.

Run from the repository root (it reads the photo the tests use, tests/data/opencv/photos):

    .venv/bin/python examples/select_on_a_photo.py
"""

from pathlib import Path

import numpy as np

import shapegrasp
from shapegrasp.plotting import write_selection_figures
from shapegrasp.shapes import make_target

PHOTO = Path(__file__).resolve().parents[1] / "tests" / "data" / "opencv" / "photos" / "smarties.png"

image = shapegrasp.read_image(PHOTO)
region = shapegrasp.extract_object(image, (290, 210))  # a click on the red candy right of the orange one
print(f"candy: {region.area:.0f} px, centroid ({region.centroid[0]:.1f}, {region.centroid[1]:.1f})")

# The desired shape: the candy's own outline pushed in by 6 px at three angles a Barrett hand can reach.
desired = make_target("dent:at=30/150/270,depth=6,width=12", region.contour, region.centroid)
# The photo has no calibrated scale. To show the API, the candy is taken to be a 60 mm sponge-sized object
# (a user would measure px_per_mm at the object instead).
px_per_mm = np.sqrt(region.area / np.pi) / 30.0
grasp = shapegrasp.select_grasp(region.contour, desired, center=region.centroid, px_per_mm=px_per_mm)
for f in grasp.fingers:
    print(f"{f.name}: theta {f.theta_deg:5.1f} deg, push {f.push_px:4.1f} px along its path")
print(f"spread the hand to {grasp.commands['spread_deg']:g} deg and turn it by {grasp.commands['rotation_deg']:g} deg")

for path in write_selection_figures("out/example-photo", grasp, image, region.contour, desired):
    print("wrote", path)
