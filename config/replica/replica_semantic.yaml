%YAML:1.0
# Replica with semantics, Semantic-NeRF release (rgb/, depth/ in mm, semantic_class/, traj_w_c.txt).
# 640x480 rendered with a 90-degree horizontal field of view: fx = fy = W/2, cx = (W-1)/2.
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
Stereo.ThDepth: 50.0
Stereo.b: 0.08

ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Dataset.layout: "replica-semantic-nerf"

# --- GaussianMapping (this project) -----------------------------------------------------------
Gaussian.pyramidLevels: 3
Gaussian.lambdaRgb: 0.2
Gaussian.lambdaSemantic: 0.2
Gaussian.useDepth: 1
Gaussian.useSemantic: 1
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
