rgbds_test(rgbds_io_tests
  SOURCES
    association_test.cc
    dataset_test.cc
    image_io_test.cc
    replica_nice_reader_test.cc
    scannet_reader_test.cc
    semantic_nerf_reader_test.cc
    semantic_palette_test.cc
    seven_scenes_reader_test.cc
    sgs_reader_test.cc
    trajectory_io_test.cc
    tum_reader_test.cc
    undistortion_test.cc
  DEPS rgbds_io opencv_imgcodecs)
