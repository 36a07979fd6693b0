"""A NAOqi script as it would be written for a real robot: nothing but ``qi``, services by their NAOqi names.

Start a stub first (``romeo naoqi-stub``), then run ``python docs/examples/naoqi_script.py``
(``NAOQI_URL=tcp://ROBOT:9559`` points it at a real robot instead).
"""

import os
import time

import numpy as np
import qi

session = qi.Session()
session.connect(os.environ.get("NAOQI_URL", "tcp://127.0.0.1:9559"))
motion = session.service("ALMotion")
memory = session.service("ALMemory")
video = session.service("ALVideoDevice")

motion.wakeUp()
print("RArm joints:", motion.getBodyNames("RArm"))
elbow = "RElbowYaw"
start = motion.getAngles(elbow, True)[0]
motion.setAngles(elbow, start + 0.3, 0.1)  # non-blocking, at 10% of the joint's top speed
time.sleep(1.5)
print(f"{elbow}: {start:+.3f} -> {motion.getAngles(elbow, True)[0]:+.3f} rad "
      f"(ALMemory says {memory.getData(f'Device/SubDeviceList/{elbow}/Position/Sensor/Value'):+.3f})")

handle = video.subscribeCamera("example", 2, 1, 17, 30)  # depth camera, kQVGA, kDepth (uint16 mm), 30 fps
try:
    image = video.getImageRemote(handle)
    width, height, data = image[0], image[1], image[6]
    depth_mm = np.frombuffer(bytes(data), dtype="<u2").reshape(height, width)
    print(f"depth image {width}x{height}: median {np.median(depth_mm[depth_mm > 0]):.0f} mm")
finally:
    video.unsubscribe(handle)
motion.angleInterpolation(elbow, [start], [1.0], True)  # back, blocking, in 1 s
