#include "image.h"

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>
#include <vtkUnsignedCharArray.h>
#include <vtkPointData.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>

namespace pipeslam {

Image ReadPng(const std::filesystem::path& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw std::runtime_error(path.string() + ": cannot open");
  char magic[8] = {};
  probe.read(magic, 8);
  if (probe.gcount() != 8 || std::string(magic + 1, 3) != "PNG") {
    throw std::runtime_error(path.string() + ": not a PNG file");
  }
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(path.c_str());
  reader->Update();
  vtkImageData* data = reader->GetOutput();
  int dims[3];
  data->GetDimensions(dims);
  const int components = data->GetNumberOfScalarComponents();
  if (dims[0] <= 0 || dims[1] <= 0 || (components != 3 && components != 4) ||
      data->GetScalarType() != VTK_UNSIGNED_CHAR) {
    throw std::runtime_error(path.string() + ": unreadable or not 8-bit RGB(A)");
  }
  Image image;
  image.width = dims[0];
  image.height = dims[1];
  image.rgb.resize(static_cast<std::size_t>(dims[0]) * dims[1] * 3);
  const auto* src = static_cast<const unsigned char*>(data->GetScalarPointer());
  for (int y = 0; y < image.height; ++y) {
    // VTK images start at the bottom row.
    const unsigned char* row = src + static_cast<std::size_t>(image.height - 1 - y) * image.width * components;
    for (int x = 0; x < image.width; ++x) std::copy_n(row + x * components, 3, image.Pixel(x, y));
  }
  return image;
}

namespace {

vtkSmartPointer<vtkImageData> ToVtk(const Image& image) {
  auto data = vtkSmartPointer<vtkImageData>::New();
  data->SetDimensions(image.width, image.height, 1);
  data->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  auto* dst = static_cast<unsigned char*>(data->GetScalarPointer());
  for (int y = 0; y < image.height; ++y) {
    std::copy_n(image.Pixel(0, y), 3 * image.width,
                dst + static_cast<std::size_t>(image.height - 1 - y) * image.width * 3);
  }
  return data;
}

}  // namespace

std::string EncodePng(const Image& image) {
  vtkNew<vtkPNGWriter> writer;
  writer->WriteToMemoryOn();
  writer->SetInputData(ToVtk(image));
  writer->Write();
  vtkUnsignedCharArray* bytes = writer->GetResult();
  if (!bytes || bytes->GetNumberOfValues() == 0) throw std::runtime_error("PNG encoding failed");
  return std::string(reinterpret_cast<const char*>(bytes->GetPointer(0)),
                     static_cast<std::size_t>(bytes->GetNumberOfValues()));
}

void WritePng(const Image& image, const std::filesystem::path& path) {
  const vtkSmartPointer<vtkImageData> data = ToVtk(image);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  const std::filesystem::path temp = path.string() + ".tmp." + std::to_string(getpid()) + ".png";
  vtkNew<vtkPNGWriter> writer;
  writer->SetFileName(temp.c_str());
  writer->SetInputData(data);
  writer->Write();
  std::error_code ec;
  if (writer->GetErrorCode() != 0 || !std::filesystem::exists(temp, ec)) {
    std::filesystem::remove(temp, ec);
    throw std::runtime_error(path.string() + ": cannot write the PNG");
  }
  std::filesystem::rename(temp, path, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    throw std::runtime_error(path.string() + ": cannot rename the PNG into place");
  }
}

ImageComparison CompareImages(const Image& actual, const Image& golden, int threshold) {
  ImageComparison c;
  c.same_size = actual.width == golden.width && actual.height == golden.height;
  if (!c.same_size) return c;
  c.diff = golden;
  std::size_t differing = 0;
  c.max_channel_difference = 0;
  for (int y = 0; y < golden.height; ++y) {
    for (int x = 0; x < golden.width; ++x) {
      const std::uint8_t* a = actual.Pixel(x, y);
      const std::uint8_t* g = golden.Pixel(x, y);
      int worst = 0;
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::abs(int(a[k]) - int(g[k])));
      c.max_channel_difference = std::max(c.max_channel_difference, worst);
      std::uint8_t* d = c.diff.Pixel(x, y);
      if (worst > threshold) {
        ++differing;
        d[0] = 255, d[1] = 0, d[2] = 0;
      } else {
        for (int k = 0; k < 3; ++k) d[k] = static_cast<std::uint8_t>(d[k] / 4);
      }
    }
  }
  c.differing_share = static_cast<double>(differing) / (static_cast<double>(golden.width) * golden.height);
  return c;
}

}  // namespace pipeslam
