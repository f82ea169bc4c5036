#include "pipeline/imageio/opencv_io.h"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include "pipeline/imageio/opencv_io_abi.h"

namespace echosight::imageio {
namespace {

std::string program_path() {
  std::error_code ec;
  const auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.string();
}

const OpenCvIoTable* g_table = nullptr;
std::string g_error;  // why loading failed (set once, with g_table null)

void load() {
  std::string tried;
  for (const std::string& dir : plugin_search_dirs(program_path())) {
    const std::string path = dir + "/" + kPluginFile;
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
      tried += "\n  " + path + ": no such file";
      continue;
    }
    // Never closed: cv::Mat buffers and OpenCV's own threads may outlive any caller.
    void* lib = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) {
      const char* why = ::dlerror();
      tried += "\n  " + path + ": " + (why ? why : "dlopen failed");
      continue;
    }
    using Entry = const OpenCvIoTable* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(lib, "echosight_opencv_io_table"));
    const OpenCvIoTable* t = entry ? entry() : nullptr;
    if (t == nullptr) {
      tried += "\n  " + path + ": no echosight_opencv_io_table (not an echosight plugin)";
      continue;
    }
    if (t->abi_version != kOpenCvIoAbiVersion) {
      tried += "\n  " + path + ": plugin ABI version " + std::to_string(t->abi_version) +
               ", this program needs " + std::to_string(kOpenCvIoAbiVersion) +
               " (a plugin from another echosight build)";
      continue;
    }
    g_table = t;
    return;
  }
  g_error = std::string("OpenCV image/video I/O: cannot load the plugin ") + kPluginFile +
            "; tried:" + tried +
            "\n(set ECHOSIGHT_PLUGIN_DIR to the folder that holds it, or reinstall echosight)";
}

const OpenCvIoTable& table() {
  static std::once_flag once;
  std::call_once(once, load);
  if (g_table == nullptr) throw std::runtime_error(g_error);
  return *g_table;
}

}  // namespace

std::vector<std::string> plugin_search_dirs(const std::string& exe_path) {
  if (const char* env = std::getenv("ECHOSIGHT_PLUGIN_DIR"); env != nullptr && *env != '\0')
    return {env};
  std::vector<std::string> dirs;
  if (!exe_path.empty()) {
    const std::filesystem::path beside =
        std::filesystem::path(exe_path).parent_path() / ECHOSIGHT_PLUGIN_RELDIR;
    dirs.push_back(beside.lexically_normal().string());
  }
  dirs.emplace_back(ECHOSIGHT_BUILD_PLUGIN_DIR);
  return dirs;
}

void require() { (void)table(); }

cv::Mat imread(const std::string& path, int flags) { return table().imread(path, flags); }
bool imwrite(const std::string& path, const cv::Mat& img, const std::vector<int>& params) {
  return table().imwrite(path, img, params);
}
bool imencode(const std::string& ext, const cv::Mat& img, std::vector<std::uint8_t>* buf,
              const std::vector<int>& params) {
  return table().imencode(ext, img, buf, params);
}
cv::Mat imdecode(const std::vector<std::uint8_t>& buf, int flags) {
  return table().imdecode(buf, flags);
}

bool VideoCapture::open(const std::string& uri, int api_preference) {
  release();
  handle_ = table().capture_open(uri, api_preference);
  return handle_ != nullptr;
}
bool VideoCapture::read(cv::Mat& frame) {
  return handle_ != nullptr && table().capture_read(handle_, &frame);
}
double VideoCapture::get(int prop) const {
  return handle_ != nullptr ? table().capture_get(handle_, prop) : 0.0;
}
bool VideoCapture::set(int prop, double value) {
  return handle_ != nullptr && table().capture_set(handle_, prop, value);
}
void VideoCapture::release() noexcept {
  // A handle exists only once the table loaded, so table() cannot throw here.
  if (handle_ != nullptr) g_table->capture_close(handle_);
  handle_ = nullptr;
}

VideoWriter::VideoWriter(const std::string& path, int fourcc, double fps, cv::Size size,
                         bool is_color)
    : handle_(table().writer_open(path, fourcc, fps, size.width, size.height, is_color)) {}
void VideoWriter::write(const cv::Mat& frame) {
  if (handle_ != nullptr) table().writer_write(handle_, frame);
}
void VideoWriter::release() noexcept {
  if (handle_ != nullptr) g_table->writer_close(handle_);
  handle_ = nullptr;
}

}  // namespace echosight::imageio
