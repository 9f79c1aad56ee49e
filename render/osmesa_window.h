// The one place that knows how pictures are made with no display and no GPU (see
// ../shared/PLATFORM-NOTES.md): Debian's VTK is built for X only, so the program owns an OSMesa
// context (llvmpipe) and hands it to a vtkGenericOpenGLRenderWindow.
#pragma once

#include <vtkSmartPointer.h>

#include <memory>

class vtkGenericOpenGLRenderWindow;

namespace pipeslam {

class OffscreenWindow {
 public:
  // Throws std::runtime_error when OSMesa cannot give a 3.3 core context.
  OffscreenWindow(int width, int height);
  ~OffscreenWindow();
  OffscreenWindow(const OffscreenWindow&) = delete;
  OffscreenWindow& operator=(const OffscreenWindow&) = delete;

  vtkGenericOpenGLRenderWindow* Window() const { return window_; }

 private:
  struct Context;
  std::unique_ptr<Context> context_;
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window_;
};

}  // namespace pipeslam
