rgbds_library(rgbds_synth
  SOURCES
    camera_path.cc
    renderer.cc
    scene.cc
    sensor_noise.cc
    sequence_writer.cc
    synthetic_sequence.cc
    texture.cc
  PUBLIC_DEPS rgbds_core rgbds_io
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc OpenMP::OpenMP_CXX)
