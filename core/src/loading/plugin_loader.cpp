#include "loading/plugin_loader.hpp"

#include "process/child.hpp"

#include <map>
#include <mutex>
#include <optional>
#include <system_error>

#include <boost/dll/runtime_symbol_info.hpp>
#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>
#include <chrono>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <elf.h>
#include <fstream>
#include <filesystem>
#include <set>
#include <sstream>

namespace vantage {

const char* toString(LoadFailure failure) {
  switch (failure) {
    case LoadFailure::NotFound: return "not found";
    case LoadFailure::NotAPlugin: return "not a plugin";
    case LoadFailure::AbiMismatch: return "ABI/version mismatch";
    case LoadFailure::DuplicateName: return "duplicate name";
    case LoadFailure::InvalidDescription: return "invalid description";
    case LoadFailure::RegistrationThrew: return "registration threw";
    case LoadFailure::CrashedWhileLoading: return "crashed while loading";
  }
  return "?";
}

}  // namespace vantage

namespace vantage::core {
namespace fs = std::filesystem;

namespace {
bool isIdentifier(const std::string& s) {
  if (s.empty() || !std::isalpha(static_cast<unsigned char>(s[0]))) return false;
  return std::all_of(s.begin(), s.end(),
                     [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

class CollectingRegistry final : public sdk::Registry {
 public:
  void add(sdk::RelationDescriptor descriptor, sdk::RelationFactory factory) override {
    entries.emplace_back(std::move(descriptor), std::move(factory));
  }
  std::vector<std::pair<sdk::RelationDescriptor, sdk::RelationFactory>> entries;
};

// The names of a shared library's exported dynamic symbols, read from its file without
// loading it. Boost 1.74's library_info reads the static symbol table (absent from stripped
// libraries) and may pair it with the wrong string table, so the dynamic one is read here.
// Throws std::runtime_error when the file is not a 64-bit ELF shared object.
std::vector<std::string> exportedSymbols(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open file");
  in.seekg(0, std::ios::end);
  const auto file_size = static_cast<std::uint64_t>(in.tellg());
  auto read = [&](std::uint64_t offset, void* out, std::size_t n) {
    if (offset > file_size || n > file_size - offset) throw std::runtime_error("truncated ELF file");
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(static_cast<char*>(out), static_cast<std::streamsize>(n));
    if (!in) throw std::runtime_error("cannot read ELF file");
  };
  Elf64_Ehdr header{};
  if (file_size < sizeof(header)) throw std::runtime_error("not an ELF file");
  read(0, &header, sizeof(header));
  if (std::memcmp(header.e_ident, ELFMAG, SELFMAG) != 0) throw std::runtime_error("not an ELF file");
  if (header.e_ident[EI_CLASS] != ELFCLASS64) throw std::runtime_error("not a 64-bit ELF file");
  if (header.e_type != ET_DYN) throw std::runtime_error("not an ELF shared object");
  if (header.e_shentsize != sizeof(Elf64_Shdr)) throw std::runtime_error("unexpected ELF section header size");
  // Every size the file claims is bounded by the file's own before anything is allocated.
  auto within = [&](std::uint64_t offset, std::uint64_t n) { return offset <= file_size && n <= file_size - offset; };
  if (!within(header.e_shoff, std::uint64_t{header.e_shnum} * sizeof(Elf64_Shdr)))
    throw std::runtime_error("ELF section headers lie beyond the end of the file");
  std::vector<Elf64_Shdr> sections(header.e_shnum);
  for (std::size_t i = 0; i < sections.size(); ++i)
    read(header.e_shoff + i * sizeof(Elf64_Shdr), &sections[i], sizeof(Elf64_Shdr));
  std::vector<std::string> names;
  for (const auto& section : sections) {
    if (section.sh_type != SHT_DYNSYM || section.sh_link >= sections.size()) continue;
    const Elf64_Shdr& strings = sections[section.sh_link];
    if (!within(strings.sh_offset, strings.sh_size)) throw std::runtime_error("ELF string table lies beyond the end of the file");
    if (section.sh_entsize != sizeof(Elf64_Sym)) throw std::runtime_error("unexpected ELF symbol entry size");
    if (!within(section.sh_offset, section.sh_size)) throw std::runtime_error("ELF symbol table lies beyond the end of the file");
    std::vector<char> text(strings.sh_size + 1, '\0');
    read(strings.sh_offset, text.data(), strings.sh_size);
    const std::size_t count = section.sh_size / section.sh_entsize;
    for (std::size_t i = 0; i < count; ++i) {
      Elf64_Sym symbol{};
      read(section.sh_offset + i * section.sh_entsize, &symbol, sizeof(symbol));
      const bool defined = symbol.st_shndx != SHN_UNDEF;
      const bool global = ELF64_ST_BIND(symbol.st_info) != STB_LOCAL;
      const bool visible = ELF64_ST_VISIBILITY(symbol.st_other) == STV_DEFAULT;
      if (defined && global && visible && symbol.st_name < strings.sh_size) names.emplace_back(&text[symbol.st_name]);
    }
  }
  return names;
}

std::string describeStamp(const sdk::AbiStamp& s) {
  std::ostringstream out;
  out << "abi " << s.abi_version << ", sdk " << s.sdk_version_major << "." << s.sdk_version_minor
      << ", descriptor " << s.sizeof_descriptor << " B, fact " << s.sizeof_fact << " B, c++ abi "
      << s.cxx_abi;
  return out.str();
}
}  // namespace

std::string validateDescriptor(const sdk::RelationDescriptor& d) {
  if (!isIdentifier(d.name)) return "relation name '" + d.name + "' is not an identifier";
  if (d.version.empty()) return "no version";
  if (d.dependencies.empty())
    return "no dependencies declared: the scheduler could never re-evaluate it";
  if (d.predicates.empty()) return "no predicates declared";
  for (const auto& p : d.predicates)
    if (!isIdentifier(p)) return "predicate '" + p + "' is not an identifier";
  // Enumerations and numbers crossing the ABI are checked: a plugin built against a newer
  // SDK, or one that casts, may hand over any bit pattern.
  if (static_cast<unsigned>(d.cost) > static_cast<unsigned>(sdk::CostClass::Expensive)) return "cost class out of range";
  if (static_cast<unsigned>(d.trigger) > static_cast<unsigned>(sdk::Trigger::OnDemand)) return "trigger out of range";
  if (static_cast<unsigned>(d.reads) > static_cast<unsigned>(sdk::Reads::Scene)) return "reads out of range";
  if (static_cast<unsigned>(d.subject) > static_cast<unsigned>(sdk::ArgumentKind::Entity) ||
      static_cast<unsigned>(d.object) > static_cast<unsigned>(sdk::ArgumentKind::Entity))
    return "argument kind out of range";
  constexpr unsigned kAllAspects = static_cast<unsigned>(sdk::Aspect::Pose) | static_cast<unsigned>(sdk::Aspect::Shape) |
                                   static_cast<unsigned>(sdk::Aspect::Gaze) | static_cast<unsigned>(sdk::Aspect::Pointing);
  for (const auto& dep : d.dependencies) {
    if (static_cast<unsigned>(dep.role) > static_cast<unsigned>(sdk::Role::Between)) return "dependency role out of range";
    const auto aspect = static_cast<unsigned>(dep.aspect);
    if (aspect == 0 || (aspect & ~kAllAspects) != 0) return "dependency aspect out of range";
  }
  if (d.trigger == sdk::Trigger::Periodic && !(d.period > 0.0 && std::isfinite(d.period)))
    return "periodic trigger with a period that is not a positive number of seconds";
  if (!std::isfinite(d.period) || d.period < 0.0) return "period is not a finite number of seconds";
  if (d.symmetric && d.subject != d.object) return "symmetric, but its two argument kinds differ";
  std::set<std::string> names;
  for (const auto& p : d.parameters) {
    if (!isIdentifier(p.name)) return "parameter name '" + p.name + "' is not an identifier";
    if (!names.insert(p.name).second) return "parameter '" + p.name + "' declared twice";
    if (p.name == "enabled" || p.name == "trigger" || p.name == "period")
      return "parameter name '" + p.name + "' is reserved for the deployment config";
    if (std::isnan(p.min) || std::isnan(p.max) || p.min > p.max)
      return "parameter '" + p.name + "' has a range whose bounds are not numbers in order";
    if (static_cast<unsigned>(p.type) > static_cast<unsigned>(sdk::ParameterType::Choice))
      return "parameter '" + p.name + "' has a type out of range";
    if (!std::isfinite(p.default_value)) return "default of parameter '" + p.name + "' is not a finite number";
    if (!(p.default_value >= p.min && p.default_value <= p.max))
      return "default of parameter '" + p.name + "' is outside its range";
    if (p.type == sdk::ParameterType::Choice) {
      if (p.choices.empty()) return "choice parameter '" + p.name + "' has no choices";
      std::set<std::string> labels;
      bool has_default = false;
      for (const auto& c : p.choices) {
        if (c.name.empty() || !labels.insert(c.name).second)
          return "choice parameter '" + p.name + "' has an empty or repeated choice name";
        has_default = has_default || c.value == p.default_value;
      }
      if (!has_default) return "default of choice parameter '" + p.name + "' is none of its choices";
    } else if (!p.choices.empty()) {
      return "parameter '" + p.name + "' lists choices but is not of type choice";
    }
  }
  return {};
}

void PluginLoader::problem(const std::string& library, const std::string& relation, LoadFailure f,
                           const std::string& reason) {
  report_.problems.push_back({library, relation, f, reason});
}

void PluginLoader::accept(sdk::RelationDescriptor descriptor, sdk::RelationFactory factory,
                          const std::string& library, std::shared_ptr<const void> keep_alive) {
  const std::string name = descriptor.name;
  if (std::string why = validateDescriptor(descriptor); !why.empty()) {
    problem(library, name, LoadFailure::InvalidDescription, why);
    return;
  }
  // A shared parameter means one value for all who declare it: so one declaration.
  for (const auto& p : descriptor.parameters) {
    if (!p.shared) continue;
    for (const auto& [other, entry] : relations_)
      for (const auto& q : entry.descriptor.parameters)
        if (q.name == p.name && (!q.shared || q.type != p.type || q.default_value != p.default_value ||
                                 q.min != p.min || q.max != p.max || q.unit != p.unit)) {
          problem(library, name, LoadFailure::InvalidDescription,
                  "shared parameter '" + p.name + "' is declared differently by relation '" + other +
                      "' (a shared parameter has one declaration, in the SDK)");
          return;
        }
  }
  if (auto it = relations_.find(name); it != relations_.end()) {
    problem(library, name, LoadFailure::DuplicateName,
            "relation '" + name + "' is already provided by " + it->second.library);
    return;
  }
  report_.loaded.push_back({descriptor, library});
  relations_[name] = {std::move(keep_alive), std::move(descriptor), std::move(factory), library};
}

void PluginLoader::addStatic(sdk::RelationDescriptor descriptor, sdk::RelationFactory factory,
                             const std::string& origin) {
  accept(std::move(descriptor), std::move(factory), origin, nullptr);
}

namespace {
// Every library ever loaded stays loaded until the process ends, accepted or rejected: code
// of a library can outlive what refers to it (a thread_local destructor, an atexit handler,
// a string's allocator), and unloading it then crashes far from the cause.
// One handle per path suffices: the loader's reference count keeps the rest mapped.
void keepLoaded(const std::string& path, std::shared_ptr<boost::dll::shared_library> library) {
  static std::mutex mutex;
  static auto* kept = new std::map<std::string, std::shared_ptr<boost::dll::shared_library>>();  // never destroyed
  std::lock_guard lock(mutex);
  kept->try_emplace(path, std::move(library));
}
}  // namespace

namespace {
// What a child process that loads @p path (running its static constructors and its
// registration function) says about it: "" when it came through, else how the child ended.
// A library that aborts, crashes, exits or hangs while loading then costs the child, not the
// host. Probed once per file version (path, size, modification time) in this process.
std::string probeInChild(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return "";  // the host's own load reports it
  const std::string version = path + "|" + std::to_string(st.st_size) + "|" + std::to_string(st.st_mtim.tv_sec) + "." +
                              std::to_string(st.st_mtim.tv_nsec);
  static std::mutex mutex;
  static auto* probed = new std::map<std::string, std::string>();  // never destroyed
  {
    std::lock_guard lock(mutex);
    if (auto it = probed->find(version); it != probed->end()) return it->second;
  }
  constexpr int kDeadlineSeconds = 20;
  ChildLimits limits;
  limits.cpu_seconds = kDeadlineSeconds;
  std::optional<Child> child;
  try {
    child.emplace(
        [&](int fd) {
          char verdict = 'L';  // cannot be loaded: the host's load says why
          if (void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL)) {
            verdict = 'S';  // a stamp the host refuses: registration is not run
            const auto* stamp = static_cast<const sdk::AbiStamp*>(::dlsym(handle, sdk::kStampSymbol));
            const sdk::AbiStamp expected = sdk::currentAbiStamp();
            auto* entry = reinterpret_cast<sdk::RegisterFunction*>(::dlsym(handle, sdk::kEntrySymbol));
            if (stamp && entry && stamp->magic == expected.magic && stamp->abi_version == expected.abi_version &&
                stamp->sizeof_descriptor == expected.sizeof_descriptor && stamp->sizeof_fact == expected.sizeof_fact &&
                stamp->cxx_abi == expected.cxx_abi) {
              verdict = 'K';
              try {
                CollectingRegistry registry;
                entry(registry);
              } catch (...) {
                verdict = 'R';  // it threw: the host's own registration reports what
              }
            }
          }
          writeAll(fd, &verdict, 1);
        },
        limits);
  } catch (const std::system_error&) {
    return "";  // no probe: the host loads it as before
  }
  std::string answer;
  const bool late = child->readAll(answer, Child::Clock::now() + std::chrono::seconds(kDeadlineSeconds), 1) ==
                    Child::Read::Late;
  const int status = child->finish(late);
  std::string outcome;
  if (late) {
    outcome = "loading it did not finish in " + std::to_string(kDeadlineSeconds) +
              " s (static constructors or registration hang); it was not loaded";
  } else if (answer.empty()) {
    if (WIFSIGNALED(status)) {
      const int sig = WTERMSIG(status);
      outcome = std::string("loading it killed the probing process (signal ") + std::to_string(sig) + ": " +
                ::strsignal(sig) + ") in its static constructors or registration; it was not loaded";
    } else if (WIFEXITED(status)) {
      outcome = "loading it ended the probing process (exit " + std::to_string(WEXITSTATUS(status)) +
                ") in its static constructors or registration; it was not loaded";
    } else {
      outcome = "loading it ended the probing process; it was not loaded";
    }
  }
  std::lock_guard lock(mutex);
  probed->emplace(version, outcome);
  return outcome;
}
}  // namespace

void PluginLoader::loadLibrary(const std::string& path) {
  // 1. The symbol table, read without running any of the library's code.
  try {
    const auto symbols = exportedSymbols(path);
    const bool has_stamp = std::find(symbols.begin(), symbols.end(), sdk::kStampSymbol) != symbols.end();
    const bool has_entry = std::find(symbols.begin(), symbols.end(), sdk::kEntrySymbol) != symbols.end();
    if (!has_stamp || !has_entry) {
      problem(path, "", LoadFailure::NotAPlugin,
              std::string("no exported '") + (has_stamp ? sdk::kEntrySymbol : sdk::kStampSymbol) +
                  "' symbol (a plugin exports both with VANTAGE_EXPORT_RELATIONS)");
      return;
    }
  } catch (const std::exception& e) {
    problem(path, "", LoadFailure::NotAPlugin, std::string("not a readable shared library: ") + e.what());
    return;
  }

  // 2. Probe it in a child process: what runs at load must not take the host down.
  if (std::string crash = probeInChild(path); !crash.empty()) {
    problem(path, "", LoadFailure::CrashedWhileLoading, crash);
    return;
  }

  // 3. Load it, and read the stamp (plain data) before calling anything.
  auto library = std::make_shared<boost::dll::shared_library>();
  try {
    library->load(path, boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local);
  } catch (const std::exception& e) {
    problem(path, "", LoadFailure::NotAPlugin, std::string("cannot be loaded: ") + e.what());
    return;
  }
  keepLoaded(path, library);
  const auto& stamp = library->get<const sdk::AbiStamp>(sdk::kStampSymbol);
  const sdk::AbiStamp expected = sdk::currentAbiStamp();
  if (stamp.magic != expected.magic) {
    problem(path, "", LoadFailure::AbiMismatch, "its ABI stamp is not a Vantage stamp");
    return;
  }
  if (stamp.abi_version != expected.abi_version || stamp.sdk_version_major != expected.sdk_version_major ||
      stamp.sizeof_descriptor != expected.sizeof_descriptor || stamp.sizeof_fact != expected.sizeof_fact ||
      stamp.cxx_abi != expected.cxx_abi) {
    problem(path, "", LoadFailure::AbiMismatch,
            "built for " + describeStamp(stamp) + "; this host has " + describeStamp(expected));
    return;
  }

  // 4. Run its registration function.
  CollectingRegistry registry;
  try {
    auto& entry = library->get<sdk::RegisterFunction>(sdk::kEntrySymbol);
    entry(registry);
  } catch (const std::exception& e) {
    problem(path, "", LoadFailure::RegistrationThrew, e.what());
    return;
  } catch (...) {
    problem(path, "", LoadFailure::RegistrationThrew, "a non-standard exception");
    return;
  }
  if (registry.entries.empty()) {
    problem(path, "", LoadFailure::InvalidDescription, "its registration function registered no relation");
    return;
  }
  for (auto& [descriptor, factory] : registry.entries)
    accept(std::move(descriptor), std::move(factory), path, library);
}

void PluginLoader::loadDirectories(const std::vector<SearchDirectory>& directories) {
  std::set<std::string> seen;
  for (const auto& [dir, required] : directories) {
    std::error_code ec;
    const std::string canonical = fs::weakly_canonical(dir, ec).string();
    if (!seen.insert(canonical.empty() ? dir : canonical).second) continue;
    report_.searched.push_back(dir);
    if (!fs::is_directory(dir, ec)) {
      if (required) problem(dir, "", LoadFailure::NotFound, "plugin directory does not exist");
      continue;
    }
    std::vector<fs::path> files;
    for (const auto& item : fs::directory_iterator(dir, ec))
      if (item.is_regular_file(ec) && item.path().extension() == ".so") files.push_back(item.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) loadLibrary(f.string());
  }
}

namespace {
std::mutex package_dirs_mutex;
std::vector<std::string>& packageDirs() {
  static std::vector<std::string> dirs;
  return dirs;
}
}  // namespace
}  // namespace vantage::core

bool vantage::registerPackagePluginDirectory(const char* directory) {
  if (!directory || !*directory) return false;
  std::lock_guard lock(core::package_dirs_mutex);
  auto& dirs = core::packageDirs();
  if (std::find(dirs.begin(), dirs.end(), directory) == dirs.end()) dirs.emplace_back(directory);
  return true;
}

namespace vantage::core {

std::vector<SearchDirectory> pluginSearchPath(const std::vector<std::string>& configured, bool with_defaults) {
  std::vector<SearchDirectory> dirs;
  for (const auto& c : configured) dirs.push_back({c, true});
  if (!with_defaults) return dirs;
  if (const char* env = std::getenv("VANTAGE_PLUGIN_PATH"); env && *env) {
    std::string all = env;
    std::size_t start = 0;
    while (start <= all.size()) {
      const std::size_t end = all.find(':', start);
      std::string item = all.substr(start, end == std::string::npos ? std::string::npos : end - start);
      if (!item.empty()) dirs.push_back({item, true});
      if (end == std::string::npos) break;
      start = end + 1;
    }
  }
  boost::system::error_code ec;
  const auto program = boost::dll::program_location(ec);
  if (!ec) {
    const fs::path beside = fs::path(program.string()).parent_path().parent_path() / "lib" / "vantage" / "plugins";
    dirs.push_back({beside.string(), false});
  }
  {
    std::lock_guard lock(package_dirs_mutex);
    for (const auto& d : packageDirs()) dirs.push_back({d, false});
  }
  dirs.push_back({VANTAGE_INSTALL_PLUGIN_DIR, false});
  // Once each, in order: the beside-the-program and installed directories often coincide.
  std::vector<SearchDirectory> unique;
  for (auto& d : dirs)
    if (std::none_of(unique.begin(), unique.end(), [&](const SearchDirectory& u) { return u.path == d.path; }))
      unique.push_back(std::move(d));
  return unique;
}

}  // namespace vantage::core
