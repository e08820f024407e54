rgbds_test(rgbds_gaussian_tests
  SOURCES
    gaussian_model_test.cc
    reference_renderer.cc rasterizer_forward_test.cc rasterizer_gradient_test.cc
    losses_test.cc image_pyramid_test.cc adam_test.cc
    fitting_test.cc
  DEPS rgbds_gaussian)
# PLY I/O and render images: its own executable because the EXR checks read files with
# OpenImageIO directly (rgbds_io keeps it private).
rgbds_test(rgbds_gaussian_ply_tests
  SOURCES gaussian_ply_test.cc render_images_test.cc
  DEPS rgbds_gaussian OpenImageIO::OpenImageIO)
