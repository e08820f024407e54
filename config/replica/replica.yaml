%YAML:1.0
# Replica, NICE-SLAM release (results/frame%06d.jpg, results/depth%06d.png, traj.txt).
# Intrinsics and depth scale from its cam_params.json; the same for all eight sequences.
File.version: "1.0"

Camera.type: "PinHole"
Camera1.fx: 600.0
Camera1.fy: 600.0
Camera1.cx: 599.5
Camera1.cy: 339.5
Camera.width: 1200
Camera.height: 680
Camera.fps: 30
Camera.RGB: 1

RGBD.DepthMapFactor: 6553.5
Stereo.ThDepth: 50.0
Stereo.b: 0.08

ORBextractor.nFeatures: 1600
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Dataset.layout: "replica-nice"

# --- GaussianMapping (this project) -----------------------------------------------------------
Gaussian.pyramidLevels: 3
Gaussian.lambdaRgb: 0.2
Gaussian.lambdaSemantic: 0.2
Gaussian.useDepth: 1
Gaussian.useSemantic: 0
# Seeding that follows the image (docs/benchmarks.md, Gaussian mapping "Figures"): a stride-2 grid,
# every pixel where the texture has detail, one seed per 4x4 pixels on flat paint (most of a
# Replica room), and seeds where the map has the right depth but the wrong colour. On
# office0 it cuts the first keyframe from 815k Gaussians to 87k and doubles the iteration rate,
# with a better PSNR on the frames that are not keyframes.
Gaussian.seedStride: 2
Gaussian.seedDetailStride: 1
Gaussian.seedFlatContrast: 0.03
Gaussian.seedColourError: 0.15

# --- Evaluation (this project) ----------------------------------------------------------------
Eval.maxTimeDifference: 0.02
Eval.protocol: ""  # empty: every-5 and non-keyframes side by side
Eval.alignment: "se3"
