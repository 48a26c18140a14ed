#pragma once
/// @file plugins.hpp
/// @brief What the plugin loader found: loaded relations and a reason for every failure.

#include <string>
#include <vector>

#include "vantage/sdk/relation.hpp"

namespace vantage {

/// Why a library or a relation in it was not loaded.
enum class LoadFailure {
  NotFound,            ///< a configured plugin path does not exist
  NotAPlugin,          ///< not a shared library, or no Vantage entry symbols
  AbiMismatch,         ///< built against an incompatible SDK
  DuplicateName,       ///< a relation of that name was already loaded
  InvalidDescription,  ///< the descriptor breaks a rule (no dependencies, bad name...)
  RegistrationThrew,   ///< the registration function threw
  /// Loading it ended the process that tried: a crash, an abort or an exit in its static
  /// constructors or registration, or no end in time. Found by a probe in a child process,
  /// before the host loads it.
  CrashedWhileLoading,
};

/// Printable name ("not found", "ABI/version mismatch"...).
const char* toString(LoadFailure failure);

/// One failure, with the library and the reason in words.
struct LoadProblem {
  std::string library;   ///< path of the library (or of the missing directory)
  std::string relation;  ///< the relation concerned, when known
  LoadFailure failure;
  std::string reason;
};

/// One relation that is ready to run.
struct LoadedRelation {
  sdk::RelationDescriptor descriptor;
  std::string library;
};

/// Everything the loader did, in search order.
struct LoadReport {
  std::vector<std::string> searched;  ///< directories, in order
  std::vector<LoadedRelation> loaded;
  std::vector<LoadProblem> problems;
};

/// Where a relation's evaluations run (deployment `relations.<name>.isolation`).
enum class Isolation {
  /// In the host's process, on its threads: the fastest. A crash in the plugin is the
  /// host's; a hang is reported by the watchdog when the relation has a deadline.
  InProcess,
  /// In a worker process forked for each batch of pairs: a crash, an exit or an evaluation
  /// past its deadline ends the worker and stops the relation; the host goes on.
  Process,
};

/// The deadline of one evaluation of a relation run with Isolation::Process when the
/// deployment sets none, in seconds.
inline constexpr double kIsolatedDeadlineSeconds = 10.0;

/// A relation that threw, broke its contract, crashed or overran its deadline while
/// evaluating one pair. The host goes on. After a throw or a broken contract the pair keeps
/// the facts it stated last; after a crash or an overrun the relation is stopped.
struct RuntimeFailure {
  std::string relation;
  std::string subject, object;
  std::string message;
  double time = 0.0;
  /// The relation was stopped by it: it is not scheduled again, and its facts are withdrawn
  /// (nothing keeps them true any more).
  bool stopped = false;
};

/// Adds the plugin directory of an installed Vantage package to the default search path
/// (after `VANTAGE_PLUGIN_PATH` and the directory beside the program, before the build's
/// configured install directory). A program built against the installed package calls it
/// before `main` through a source file the package config adds to `vantage::core`'s users
/// (see docs/embedding.md), so that a relocated install still finds its plugins. Returns
/// true, so that it can initialize a static.
bool registerPackagePluginDirectory(const char* directory);

/// What to do when a plugin fails to load.
enum class LoadPolicy {
  Lenient,  ///< report it and go on with the others
  Strict,   ///< refuse to start
};

}  // namespace vantage
