%YAML:1.0
# Settings of the embedded default sequence: `rgbds_slam synth --out DIR` (640x480, 300 frames,
# seed 1), a textured 5 x 4 x 2.6 m room with labelled furniture, exact depth and semantics, and a
# camera loop that returns to its start. The generator writes this same file (with its own header)
# as DIR/settings.yaml; for other sizes use that one. Layout: Semantic-NeRF Replica (rgb/rgb_N.png,
# depth/depth_N.png in millimetres, semantic_class/semantic_class_N.png, traj_w_c.txt).
File.version: "1.0"
Camera.type: "PinHole"
Camera1.fx: 320.0
Camera1.fy: 320.0
Camera1.cx: 319.5
Camera1.cy: 239.5
Camera.width: 640
Camera.height: 480
Camera.fps: 30
Camera.RGB: 1
RGBD.DepthMapFactor: 1000.0
Stereo.ThDepth: 40.0
Stereo.b: 0.08
ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Dataset.layout: "replica-semantic-nerf"
# The main job's Gaussian budget (tools/demo.sh runs the full system on this sequence in a few
# minutes on 2 cores): a seeding grid of every 2nd pixel, every pixel where the texture has
# detail and every 4th on flat colour, seeds also where the map's colour is wrong, and a shorter
# final refinement.
Gaussian.seedStride: 2
Gaussian.seedDetailStride: 1
Gaussian.seedFlatContrast: 0.03
Gaussian.seedColourError: 0.15
Gaussian.finalIterations: 500
# A keyframe at least every 15 degrees or 0.4 m, so that the map sees the whole sweep.
Gaussian.keyframeRotation: 15
Gaussian.keyframeTranslation: 0.4
