# Pictures (PNG) of clouds, lines and meshes: VTK off-screen rendering. Debian's
# VTK 9 renders through GLX, so an X display is needed: the current one, else
# a private Xvfb (src/display.cpp).
find_package(VTK REQUIRED COMPONENTS CommonCore CommonDataModel RenderingCore
             RenderingOpenGL2 RenderingAnnotation RenderingFreeType
             InteractionStyle IOImage)
find_package(X11 REQUIRED)
locus_add_module(render
  SOURCES src/colour.cpp src/display.cpp src/render.cpp
  DEPENDS locus::common locus::io ${PCL_LIBRARIES})
target_link_libraries(locus_render PRIVATE VTK::CommonCore VTK::CommonDataModel
  VTK::RenderingCore VTK::RenderingOpenGL2 VTK::RenderingAnnotation
  VTK::RenderingFreeType VTK::InteractionStyle VTK::IOImage X11::X11)
# The OpenGL2 and FreeType factory overrides (vtkRenderWindow::New() is null
# without them).
vtk_module_autoinit(TARGETS locus_render MODULES VTK::RenderingOpenGL2
                    VTK::RenderingFreeType VTK::InteractionStyle)
