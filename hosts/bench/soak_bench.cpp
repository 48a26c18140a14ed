#include "soak_bench.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <string>
#include <vector>

#include "vantage/deployment.hpp"
#include "vantage/engine.hpp"
#include "vantage/journal.hpp"

namespace vantage::bench {
namespace {

long rssKiB() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

struct Checkpoint {
  int update = 0;
  long rss_kib = 0;
  std::size_t periods = 0;       // history periods over every model
  std::size_t journal_held = 0;  // updates the journal holds in memory
  double journal_mib = 0;        // the journal's file and WAL on disk
};

double fileMiB(const std::string& path) {
  std::error_code ec;
  double bytes = 0;
  for (const char* suffix : {"", "-wal"}) {
    const auto size = std::filesystem::file_size(path + suffix, ec);
    if (!ec) bytes += static_cast<double>(size);
  }
  return bytes / (1024.0 * 1024.0);
}

std::vector<Checkpoint> soak(const BuiltScene& s, const EngineOptions& base, unsigned seed, int updates,
                             const Deployment& d) {
  const auto journal = std::filesystem::temp_directory_path() / ("vantage-soak-" + std::to_string(::getpid()) + ".db");
  std::filesystem::remove(journal);
  std::vector<Checkpoint> out;
  {
    EngineOptions options = base;
    options.journal_path = journal.string();
    options.journal_sync = JournalSync::Normal;
    Engine engine(d, options);
    for (const auto& a : s.agents) engine.addAgent(a);
    for (const auto& o : s.furniture) engine.addObject(o);
    for (const auto& o : s.objects) engine.addObject(o);
    Mover mover(s, seed);
    const int every = std::max(1, updates / 10);
    for (int u = 0; u <= updates; ++u) {
      if (u > 0) mover.apply(Trace::SeveralObjects, engine);
      engine.step(0.1 * u);
      if (u % every == 0 && u > 0) {
        Checkpoint c;
        c.update = u;
        c.rss_kib = rssKiB();
        for (const auto& m : engine.models()) c.periods += engine.history(m, {"?s", "?p", "?o"}).size();
        c.journal_held = engine.journal()->updates().size();
        c.journal_mib = fileMiB(journal.string());
        out.push_back(c);
        std::cout << "  update " << std::setw(7) << u << ": RSS " << std::setw(7) << c.rss_kib / 1024.0 << " MiB, "
                  << c.periods << " history periods, " << c.journal_held << " journaled updates in memory, journal file "
                  << c.journal_mib << " MiB (snapshot of update " << engine.journal()->snapshot().through << ")\n";
      }
    }
  }
  std::filesystem::remove(journal);
  std::filesystem::remove(journal.string() + "-wal");
  std::filesystem::remove(journal.string() + "-shm");
  return out;
}

}  // namespace

bool runSoakBench(const BuiltScene& s, const EngineOptions& options, unsigned seed, int updates, std::ostringstream& md) {
  // The defaults (an hour of scene time, 1e6 periods, 10,000 updates held), but the journal
  // compacted ten times in the run, so that its bound shows whatever the run's length.
  Deployment retained;
  retained.history = HistorySetting{};
  retained.history->snapshot_every = static_cast<std::uint64_t>(std::max(1, updates / 10));
  RelationSetting no_reach;  // the search would dominate the run; memory is what is measured
  no_reach.name = "reachable";
  no_reach.enabled = false;
  retained.relations["reachable"] = no_reach;
  Deployment everything = retained;
  everything.history = HistorySetting{};
  everything.history->keep_seconds = 1e12;
  everything.history->keep_periods = 1000000000000ULL;
  everything.history->keep_updates = 1000000000000ULL;
  everything.history->snapshot_every = 0;
  std::cout << "soak: " << updates << " updates of the table scene at 10 Hz (" << updates / 10.0
            << " s of scene time), journal on; default history retention, the journal compacted every "
            << *retained.history->snapshot_every << " updates\n";
  const auto a = soak(s, options, seed, updates, retained);
  std::cout << "soak: the same, keeping all history\n";
  const auto b = soak(s, options, seed, updates, everything);
  md << "| updates | RSS, retained (MiB) | periods, retained | journaled in memory | journal file, retained (MiB) | "
        "RSS, keep all (MiB) | periods, keep all | journal file, keep all (MiB) |\n"
     << "| --- | --- | --- | --- | --- | --- | --- | --- |\n";
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i)
    md << "| " << a[i].update << " | " << std::fixed << std::setprecision(1) << a[i].rss_kib / 1024.0 << " | "
       << a[i].periods << " | " << a[i].journal_held << " | " << a[i].journal_mib << " | " << b[i].rss_kib / 1024.0
       << " | " << b[i].periods << " | " << b[i].journal_mib << " |\n";
  if (a.size() < 2) return true;
  const double growth = static_cast<double>(a.back().rss_kib - a[1].rss_kib) / static_cast<double>(a[1].rss_kib);
  md << "\nRetained: RSS from update " << a[1].update << " to " << a.back().update << " grew by " << std::setprecision(1)
     << 100 * growth << " %; history periods " << a[1].periods << " -> " << a.back().periods << ".\n";
  std::cout << "soak: retained RSS growth from update " << a[1].update << " to the end: " << std::fixed << std::setprecision(1)
            << 100 * growth << " %\n";
  return growth <= 0.1;
}

}  // namespace vantage::bench
