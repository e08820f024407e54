# Sources of the module, one line per engineer's area (model/rasterizer; losses/pyramid/optimiser;
# PLY I/O).
rgbds_library(rgbds_gaussian
  SOURCES
    gaussian_model.cc compute_device.cc
    rasterizer_interface.cc cpu_rasterizer.cc rasterizer_forward_tiles.cc rasterizer_backward_tiles.cc
    losses.cc image_pyramid.cc adam.cc
    gaussian_ply.cc ply_header.cc render_images.cc
    gaussian_mapping_thread.cc
    gaussian_mapper.cc gaussian_mapper_densify.cc gaussian_mapper_seeding.cc gaussian_mapper_state.cc gaussian_map_io.cc
    view_culler.cc exposure.cc
  PUBLIC_DEPS rgbds_core rgbds_io glm::glm
  PRIVATE_DEPS OpenMP::OpenMP_CXX)
# The rasterizer's compositing loops: without -fno-trapping-math GCC will not if-convert their
# masked float compares and leaves them scalar. It changes no result (no FP-exception reliance).
set_source_files_properties(rasterizer_forward_tiles.cc rasterizer_backward_tiles.cc
                            PROPERTIES COMPILE_OPTIONS -fno-trapping-math)

if(RGBDS_CUDA)
  add_subdirectory(cuda)
  target_sources(rgbds_gaussian PRIVATE cuda_buffers.cc cuda_rasterizer.cc cuda_trainer.cc
                 cuda/adam_step.cc)
  target_link_libraries(rgbds_gaussian PRIVATE rgbds_gaussian_cuda)
  target_compile_definitions(rgbds_gaussian PRIVATE RGBDS_HAVE_CUDA=1)
endif()
