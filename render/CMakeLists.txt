# render: pictures and mesh tiles of a run, offscreen through OSMesa (no display, no GPU).
# VTK stays inside this target: its public headers hold plain data only.
find_package(VTK 9.1 REQUIRED COMPONENTS
  CommonCore CommonDataModel RenderingCore RenderingOpenGL2 RenderingFreeType
  RenderingAnnotation RenderingContext2D RenderingContextOpenGL2 ChartsCore IOImage
  InteractionStyle FiltersSources FiltersCore)
find_library(OSMESA_LIBRARY OSMesa REQUIRED)

add_library(pipeslam_render
  osmesa_window.cpp
  image.cpp
  views.cpp
  pipe_fit.cpp
  label_layout.cpp
  mesh_tiles.cpp
  live_frames.cpp
)
target_include_directories(pipeslam_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# OSMesa first, so its GL functions win over libGL's; the executable exports the glX stand-ins
# of osmesa_window.cpp to the system GLEW (-rdynamic).
target_link_libraries(pipeslam_render
  PUBLIC pipeslam_engine Eigen3::Eigen
  PRIVATE ${OSMESA_LIBRARY} ${VTK_LIBRARIES} nlohmann_json::nlohmann_json pipeslam_warnings)
target_link_options(pipeslam_render INTERFACE -rdynamic)
vtk_module_autoinit(TARGETS pipeslam_render MODULES ${VTK_LIBRARIES})
