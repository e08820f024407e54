rgbds_test(rgbds_gaussian_tests
  SOURCES
    gaussian_model_test.cc compute_device_test.cc
    reference_renderer.cc rasterizer_forward_test.cc rasterizer_gradient_test.cc
    losses_test.cc image_pyramid_test.cc adam_test.cc view_culler_test.cc
    fitting_test.cc
  DEPS rgbds_gaussian)
# PLY I/O and render images: its own executable because the EXR checks read files with
# OpenImageIO directly (rgbds_io keeps it private).
rgbds_test(rgbds_gaussian_ply_tests
  SOURCES gaussian_ply_test.cc render_images_test.cc
  DEPS rgbds_gaussian OpenImageIO::OpenImageIO)
# The mapping thread: its own executable, so that its concurrency checks can run alone (and under
# a thread sanitizer build) without the long rasterizer suites.
rgbds_test(rgbds_gaussian_mapping_thread_tests
  SOURCES gaussian_mapping_thread_test.cc
  DEPS rgbds_gaussian)
# The mapper: its own executable (it also uses the synthetic sequence and the semantic metrics).
rgbds_test(rgbds_gaussian_mapper_tests
  SOURCES gaussian_mapper_test.cc
  DEPS rgbds_gaussian rgbds_synth rgbds_eval)
# The mapper's keyframe image cache (budget, release and reload).
rgbds_test(rgbds_gaussian_keyframe_image_cache_tests
  SOURCES keyframe_image_cache_test.cc
  DEPS rgbds_gaussian)
# Saving and restoring the Gaussian map (gaussians.bin of the map database).
rgbds_test(rgbds_gaussian_map_io_tests
  SOURCES gaussian_map_io_test.cc
  DEPS rgbds_gaussian)
# The CUDA back-end against the CPU one (built wherever nvcc is; every test skips without a GPU).
if(RGBDS_CUDA)
  rgbds_test(rgbds_gaussian_cuda_tests
    SOURCES
      cuda/cuda_rasterizer_test.cc reference_renderer.cc
      cuda/cuda_loss_test.cc
      cuda/cuda_optimizer_test.cc
      cuda/cuda_trainer_test.cc
    DEPS -Wl,--no-as-needed $<TARGET_LINKER_FILE:fmt::fmt> -Wl,--as-needed rgbds_gaussian
         rgbds_gaussian_cuda)
  # Only the libraries it really uses: tools/gpu_bundle.sh carries them to a GPU machine that has
  # none of the Debian packages (image codecs and dataset readers stay out of this binary).
  # libfmt comes first on the line: otherwise the linker takes fmt's inline symbols from the first
  # archive member that defines them (an OpenImageIO user in rgbds_io, through OIIO's header-only
  # fmt) and with it OpenImageIO.
  target_link_options(rgbds_gaussian_cuda_tests PRIVATE -Wl,--as-needed)
endif()
