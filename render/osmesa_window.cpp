#include "osmesa_window.h"

#include <GL/osmesa.h>
#include <vtkCallbackCommand.h>
#include <vtkGenericOpenGLRenderWindow.h>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

// Debian's VTK resolves GL entry points through the system GLEW, which is a GLX build: it asks
// glXGetProcAddressARB and, in glewInit, glxewInit. The executable defines both (exported with
// -rdynamic, see render/CMakeLists.txt) so that GLEW gets OSMesa's functions and never touches
// X. glX* names get null: OSMesa would answer them with functions that do nothing, and GLEW
// would believe in a GLX that is not there.
extern "C" {
__attribute__((visibility("default"))) void (*glXGetProcAddressARB(const unsigned char* name))() {
  const char* n = reinterpret_cast<const char*>(name);
  if (std::strncmp(n, "glX", 3) == 0) return nullptr;
  return reinterpret_cast<void (*)()>(OSMesaGetProcAddress(n));
}
__attribute__((visibility("default"))) void (*glXGetProcAddress(const unsigned char* name))() {
  return glXGetProcAddressARB(name);
}
__attribute__((visibility("default"))) unsigned int glxewInit() { return 0; }  // GLEW_OK
}

namespace pipeslam {

struct OffscreenWindow::Context {
  OSMesaContext context = nullptr;
  std::vector<unsigned char> buffer;
  int width = 0, height = 0;
  bool MakeCurrent() {
    return OSMesaMakeCurrent(context, buffer.data(), GL_UNSIGNED_BYTE, width, height) == GL_TRUE;
  }
  ~Context() {
    if (context) OSMesaDestroyContext(context);
  }
};

OffscreenWindow::OffscreenWindow(int width, int height)
    : context_(std::make_unique<Context>()) {
  if (width < 16 || height < 16 || width > 8192 || height > 8192) {
    throw std::runtime_error("image size " + std::to_string(width) + "x" +
                             std::to_string(height) + ": must be 16..8192 pixels each way");
  }
  const int attributes[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24,
                            OSMESA_STENCIL_BITS, 8, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                            OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
  context_->context = OSMesaCreateContextAttribs(attributes, nullptr);
  if (!context_->context) throw std::runtime_error("OSMesa: no OpenGL 3.3 core context");
  context_->buffer.resize(static_cast<std::size_t>(width) * height * 4);
  context_->width = width;
  context_->height = height;
  if (!context_->MakeCurrent()) throw std::runtime_error("OSMesa: cannot make the context current");

  window_ = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  window_->SetSize(width, height);
  window_->SetOwnContext(false);
  window_->SetIsDirect(true);
  window_->SetSupportsOpenGL(1);
  window_->SetReadyForRendering(true);
  window_->SetIsCurrent(true);
  window_->SetOffScreenRendering(1);
  window_->SetMultiSamples(0);

  vtkNew<vtkCallbackCommand> make_current;
  make_current->SetClientData(context_.get());
  make_current->SetCallback([](vtkObject*, unsigned long, void* client, void*) {
    static_cast<Context*>(client)->MakeCurrent();
  });
  window_->AddObserver(vtkCommand::WindowMakeCurrentEvent, make_current);
  vtkNew<vtkCallbackCommand> is_current;
  is_current->SetClientData(context_.get());
  is_current->SetCallback([](vtkObject*, unsigned long, void* client, void* answer) {
    *static_cast<bool*>(answer) = OSMesaGetCurrentContext() == static_cast<Context*>(client)->context;
  });
  window_->AddObserver(vtkCommand::WindowIsCurrentEvent, is_current);
  vtkNew<vtkCallbackCommand> frame;
  frame->SetCallback([](vtkObject*, unsigned long, void*, void*) { glFinish(); });
  window_->AddObserver(vtkCommand::WindowFrameEvent, frame);
}

OffscreenWindow::~OffscreenWindow() {
  if (window_) {
    context_->MakeCurrent();
    window_->Finalize();
    window_ = nullptr;
  }
}

}  // namespace pipeslam
