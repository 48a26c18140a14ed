// Opening a journal for inspection: SQLite's reader, the schema check, every record's
// checksum. Inspection never writes, so the input file is read as it is.
#include "fuzz_support.hpp"
#include "vantage/journal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vantage::fuzz::inputFile("journal.db", data, size);
  return vantage::fuzz::expectOnlyInputErrors([&] {
    vantage::Journal journal(path, vantage::JournalSync::Normal, vantage::JournalAccess::Inspect);
    (void)journal.changes();
  });
}
