#include "dsf/envs/mujoco/mujoco_model.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>

#include "dsf/core/check.h"

namespace dsf {
namespace {

// A MuJoCo error (mju_error) as a C++ exception.
//
// MuJoCo's default error handler prints and calls exit(); a handler that
// returns lets MuJoCo continue past the error. So the installed handler
// throws this, and the API boundaries catch it: LoadModel / LoadModelFromXml
// turn it into a Status (a bad model file is a user-facing failure), while
// environment Steps turn it into a DSF_CHECK failure (a simulation that
// MuJoCo cannot continue is a broken invariant of the environment). Both keep
// MuJoCo's message. The exception unwinds through MuJoCo's C frames, which
// carry unwind tables (.eh_frame) on the Debian build; those frames hold no
// resources of ours, and the mjData they worked on must be reset or dropped.
class MujocoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The last MuJoCo warning text raised on this thread (mju_warning), kept so
// TakeWarnings can show MuJoCo's own words. A fixed buffer: a warning inside
// mj_step must not allocate.
thread_local char last_warning[1024] = "";

void ThrowMujocoError(const char* message) {
  throw MujocoError(std::string("MuJoCo error: ") + message);
}

void KeepMujocoWarning(const char* message) {
  std::snprintf(last_warning, sizeof(last_warning), "%s", message);
}

// MuJoCo's error and warning hooks are process-wide function pointers; they
// are set once, before the first model is compiled or data made. (While
// mj_loadXML compiles, MuJoCo's compiler catches engine errors through
// thread-local handlers of its own and reports them in the error buffer.)
void InstallMujocoHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_error = ThrowMujocoError;
    mju_user_warning = KeepMujocoWarning;
  });
}

// The names of mjtWarning, in enum order.
constexpr const char* kWarningNames[mjNWARNING] = {
    "singular inertia",       // mjWARN_INERTIA
    "contact list full",      // mjWARN_CONTACTFULL
    "constraint list full",   // mjWARN_CNSTRFULL
    "visual geom list full",  // mjWARN_VGEOMFULL
    "bad qpos",               // mjWARN_BADQPOS
    "bad qvel",               // mjWARN_BADQVEL
    "bad qacc",               // mjWARN_BADQACC
    "bad ctrl",               // mjWARN_BADCTRL
};

std::shared_ptr<const mjModel> Share(mjModel* m) {
  return std::shared_ptr<const mjModel>(m, MjModelDeleter());
}

// mj_loadXML of `path` (inside `vfs` when it is not null); the compiler's
// message on failure, and a failure on a compiler warning too.
StatusOr<std::shared_ptr<const mjModel>> Compile(const std::string& path,
                                                 const mjVFS* vfs) {
  InstallMujocoHandlers();
  // mj_loadXML keeps process-wide state (the last parsed model, for
  // mj_saveLastXML), so compiles are serialized
  static std::mutex compile_mutex;
  std::lock_guard<std::mutex> lock(compile_mutex);
  char error[1024] = "";
  mjModel* m = nullptr;
  try {
    m = mj_loadXML(path.c_str(), vfs, error, sizeof(error));
  } catch (const MujocoError& e) {
    std::snprintf(error, sizeof(error), "%s", e.what());
  }
  if (m == nullptr) {
    return Status::InvalidArgument("MuJoCo could not load " + path + ": " +
                                   error);
  }
  if (error[0] != '\0') {
    mj_deleteModel(m);
    return Status::InvalidArgument("MuJoCo warned while compiling " + path +
                                   " (fix the model): " + error);
  }
  return Share(m);
}

}  // namespace

std::string ModelsDir() {
  const char* dir = std::getenv("DSF_MODELS_DIR");
  if (dir != nullptr && dir[0] != '\0') return dir;
  // an installed dsf: bin/dsf beside share/dsf/models (cmake/install.cmake)
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path() / ".." / "share" / "dsf" /
                               "models";
    if (fs::is_directory(installed, ec)) return installed.lexically_normal();
  }
  return DSF_DEFAULT_MODELS_DIR;
}

StatusOr<std::shared_ptr<const mjModel>> LoadModel(const std::string& file) {
  namespace fs = std::filesystem;

  // the path: absolute as given, else inside the models directory
  fs::path path(file);
  if (!path.is_absolute()) path = fs::path(ModelsDir()) / path;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    return Status::NotFound("MuJoCo model file " + path.string() +
                            " not found (models are looked up in " +
                            ModelsDir() + "; set DSF_MODELS_DIR to change)");
  }
  const std::string key = fs::weakly_canonical(path, ec).string();

  // Process state on purpose (besides MuJoCo's own hooks, the only mutable
  // global of dsf): docs/design.md §4.2 asks for one shared immutable mjModel
  // per model file, so environments made independently (by the registry, in any
  // order) must find each other's model. The cache holds weak references
  // only, so a model is freed with its last environment, and a mutex guards
  // it because environments may be made on several threads.
  static std::mutex cache_mutex;
  static std::map<std::string, std::weak_ptr<const mjModel>> cache;
  std::lock_guard<std::mutex> lock(cache_mutex);
  if (auto it = cache.find(key); it != cache.end()) {
    if (std::shared_ptr<const mjModel> model = it->second.lock()) return model;
  }
  DSF_ASSIGN_OR_RETURN(std::shared_ptr<const mjModel> model,
                       Compile(key, nullptr));
  cache[key] = model;
  return model;
}

StatusOr<std::shared_ptr<const mjModel>> LoadModelFromXml(
    std::string_view xml) {
  // MuJoCo 2.2.2 reads XML only from a file, so the text becomes the one
  // file of a virtual file system (the mjVFS is megabytes: on the heap)
  constexpr const char* kName = "inline.xml";
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) !=
      0) {
    mj_deleteVFS(vfs.get());
    return Status::Internal(
        "MuJoCo could not make a virtual file for the inline model");
  }
  const int i = mj_findFileVFS(vfs.get(), kName);
  DSF_CHECK_GE(i, 0);
  std::memcpy(vfs->filedata[i], xml.data(), xml.size());
  StatusOr<std::shared_ptr<const mjModel>> model = Compile(kName, vfs.get());
  mj_deleteVFS(vfs.get());
  return model;
}

MjDataPtr MakeData(const mjModel& model) {
  InstallMujocoHandlers();
  mjData* d = nullptr;
  try {
    d = mj_makeData(&model);
  } catch (const MujocoError& e) {
    DSF_CHECK_MSG(false, "MuJoCo could not make mjData: " << e.what());
  }
  DSF_CHECK_MSG(d != nullptr, "MuJoCo could not make mjData");
  return MjDataPtr(d);
}

Status TakeWarnings(mjData* d) {
  // the common case allocates nothing
  bool any = false;
  for (int i = 0; i < mjNWARNING; ++i) any = any || d->warning[i].number > 0;
  if (!any) return Status::Ok();

  // every raised warning by name, its count and MuJoCo's last info index
  std::string message =
      "MuJoCo warning at time " + std::to_string(d->time) + ":";
  for (int i = 0; i < mjNWARNING; ++i) {
    const mjWarningStat& w = d->warning[i];
    if (w.number == 0) continue;
    message += std::string(" ") + kWarningNames[i] + " (" +
               std::to_string(w.number) + "x, index " +
               std::to_string(w.lastinfo) + ");";
    d->warning[i].number = 0;
    d->warning[i].lastinfo = 0;
  }
  if (last_warning[0] != '\0') {
    message += std::string(" MuJoCo says: ") + last_warning;
    last_warning[0] = '\0';
  }
  return Status::Internal(message);
}

void ForwardOrDie(const mjModel& m, mjData* d, const char* who) {
  try {
    mj_forward(&m, d);
  } catch (const std::exception& e) {
    DSF_CHECK_MSG(false, who << ": " << e.what());
  }
  const Status warnings = TakeWarnings(d);
  DSF_CHECK_MSG(warnings.ok(), who << ": " << warnings.message());
}

void StepFramesOrDie(const mjModel& m, mjData* d,
                     std::span<const double> control, int frame_skip,
                     const char* who) {
  DSF_CHECK_EQ(control.size(), static_cast<size_t>(m.nu));
  for (int j = 0; j < m.nu; ++j) d->ctrl[j] = control[j];
  try {
    for (int k = 0; k < frame_skip; ++k) mj_step(&m, d);
  } catch (const std::exception& e) {
    DSF_CHECK_MSG(false, who << ": " << e.what());
  }
  const Status warnings = TakeWarnings(d);
  DSF_CHECK_MSG(warnings.ok(), who << ": " << warnings.message());
}

}  // namespace dsf
