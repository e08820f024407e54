%YAML:1.0
# ScanNet scene0000_00: colour is resized to the 640x480 depth resolution and the depth
# intrinsics (intrinsic/intrinsic_depth.txt of this scene) are used. Other scenes have their own
# intrinsics: copy this file and take fx/fy/cx/cy from the scene's intrinsic_depth.txt.
File.version: "1.0"

Camera.type: "PinHole"
Camera1.fx: 577.59
Camera1.fy: 578.73
Camera1.cx: 318.91
Camera1.cy: 242.68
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
Dataset.layout: "scannet"
Dataset.scannetLabelMap: "scannetv2-labels.combined.tsv"

# --- GaussianMapping (this project) -----------------------------------------------------------
Gaussian.pyramidLevels: 3
Gaussian.lambdaRgb: 0.2
Gaussian.lambdaSemantic: 0.2
Gaussian.useDepth: 1
Gaussian.useSemantic: 1

# --- Evaluation (this project) ----------------------------------------------------------------
Eval.maxTimeDifference: 0.02
Eval.protocol: ""  # empty: every-5 and non-keyframes side by side
Eval.alignment: "se3"
