#include "scheduling/isolated_evaluation.hpp"

#include <cstring>
#include <sstream>
#include <system_error>

#include "process/child.hpp"

namespace vantage::core {
namespace {

class Writer {
 public:
  void u32(std::uint32_t v) { raw(&v, sizeof(v)); }
  void u8(std::uint8_t v) { raw(&v, sizeof(v)); }
  void f64(double v) { raw(&v, sizeof(v)); }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size()));
    out_.append(s);
  }
  std::string take() { return std::move(out_); }

 private:
  void raw(const void* p, std::size_t n) { out_.append(static_cast<const char*>(p), n); }
  std::string out_;
};

// Reads a frame's content; every read is checked against what is left.
class Reader {
 public:
  Reader(const char* data, std::size_t size) : p_(data), left_(size) {}
  bool u32(std::uint32_t& v) { return raw(&v, sizeof(v)); }
  bool u8(std::uint8_t& v) { return raw(&v, sizeof(v)); }
  bool f64(double& v) { return raw(&v, sizeof(v)); }
  bool str(std::string& s) {
    std::uint32_t n = 0;
    if (!u32(n) || n > left_) return false;
    s.assign(p_, n);
    p_ += n;
    left_ -= n;
    return true;
  }
  bool done() const { return left_ == 0; }

 private:
  bool raw(void* v, std::size_t n) {
    if (n > left_) return false;
    std::memcpy(v, p_, n);
    p_ += n;
    left_ -= n;
    return true;
  }
  const char* p_;
  std::size_t left_;
};

void writeValue(Writer& w, const sdk::MeasureValue& value) {
  w.u8(static_cast<std::uint8_t>(value.index()));
  if (const auto* d = std::get_if<double>(&value)) w.f64(*d);
  else if (const auto* b = std::get_if<bool>(&value)) w.u8(*b ? 1 : 0);
  else if (const auto* s = std::get_if<std::string>(&value)) w.str(*s);
  else if (const auto* list = std::get_if<std::vector<std::string>>(&value)) {
    w.u32(static_cast<std::uint32_t>(list->size()));
    for (const auto& item : *list) w.str(item);
  } else if (const auto* numbers = std::get_if<std::vector<double>>(&value)) {
    w.u32(static_cast<std::uint32_t>(numbers->size()));
    for (double x : *numbers) w.f64(x);
  }
}

bool readValue(Reader& r, sdk::MeasureValue& value) {
  std::uint8_t kind = 0;
  if (!r.u8(kind)) return false;
  switch (kind) {
    case 0: {
      double d = 0;
      if (!r.f64(d)) return false;
      value = d;
      return true;
    }
    case 1: {
      std::uint8_t b = 0;
      if (!r.u8(b)) return false;
      value = b != 0;
      return true;
    }
    case 2: {
      std::string s;
      if (!r.str(s)) return false;
      value = std::move(s);
      return true;
    }
    case 3: {
      std::uint32_t n = 0;
      if (!r.u32(n)) return false;
      std::vector<std::string> list;
      for (std::uint32_t i = 0; i < n; ++i) {
        std::string s;
        if (!r.str(s)) return false;
        list.push_back(std::move(s));
      }
      value = std::move(list);
      return true;
    }
    case 4: {
      std::uint32_t n = 0;
      if (!r.u32(n)) return false;
      std::vector<double> numbers;
      for (std::uint32_t i = 0; i < n; ++i) {
        double x = 0;
        if (!r.f64(x)) return false;
        numbers.push_back(x);
      }
      value = std::move(numbers);
      return true;
    }
    default: return false;
  }
}

}  // namespace

std::string encodeAnswer(std::uint32_t index, const IsolatedAnswer& answer) {
  Writer w;
  w.u32(index);
  w.u8(answer.failure ? 1 : 0);
  if (answer.failure) {
    w.str(*answer.failure);
  } else {
    w.u32(static_cast<std::uint32_t>(answer.facts.size()));
    for (const auto& f : answer.facts) {
      w.str(f.subject);
      w.str(f.predicate);
      w.str(f.object);
      w.str(f.model);
      w.u32(static_cast<std::uint32_t>(f.measurement.size()));
      for (const auto& [name, value] : f.measurement) {
        w.str(name);
        writeValue(w, value);
      }
    }
  }
  const std::string body = w.take();
  Writer frame;
  frame.str(body);
  return frame.take();
}

bool decodeAnswers(std::string& buffer, std::vector<std::pair<std::uint32_t, IsolatedAnswer>>& out) {
  std::size_t at = 0;
  for (;;) {
    std::uint32_t size = 0;
    if (buffer.size() - at < sizeof(size)) break;
    std::memcpy(&size, buffer.data() + at, sizeof(size));
    if (buffer.size() - at - sizeof(size) < size) break;  // the rest of the frame is still coming
    Reader r(buffer.data() + at + sizeof(size), size);
    at += sizeof(size) + size;
    std::uint32_t index = 0;
    std::uint8_t failed = 0;
    IsolatedAnswer answer;
    if (!r.u32(index) || !r.u8(failed)) return false;
    if (failed) {
      std::string why;
      if (!r.str(why)) return false;
      answer.failure = std::move(why);
    } else {
      std::uint32_t facts = 0;
      if (!r.u32(facts)) return false;
      for (std::uint32_t i = 0; i < facts; ++i) {
        sdk::Fact f;
        std::uint32_t measures = 0;
        if (!r.str(f.subject) || !r.str(f.predicate) || !r.str(f.object) || !r.str(f.model) || !r.u32(measures))
          return false;
        for (std::uint32_t m = 0; m < measures; ++m) {
          std::string name;
          sdk::MeasureValue value;
          if (!r.str(name) || !readValue(r, value)) return false;
          f.measurement.emplace_back(std::move(name), std::move(value));
        }
        answer.facts.push_back(std::move(f));
      }
    }
    if (!r.done()) return false;
    out.emplace_back(index, std::move(answer));
  }
  buffer.erase(0, at);
  return true;
}

IsolatedRun runIsolated(std::size_t count, const std::function<IsolatedAnswer(std::size_t)>& evaluate,
                        double deadline_seconds) {
  IsolatedRun run;
  run.answers.resize(count);
  if (count == 0) return run;
  ChildLimits limits;
  limits.keep_stderr = true;  // a plugin's own diagnostics still reach the host's log
  std::optional<Child> worker;
  try {
    worker.emplace(
        [&](int fd) {
          for (std::size_t i = 0; i < count; ++i) {
            const std::string frame = encodeAnswer(static_cast<std::uint32_t>(i), evaluate(i));
            if (!writeAll(fd, frame.data(), frame.size())) return;
          }
        },
        limits);
  } catch (const std::system_error& e) {
    for (auto& a : run.answers) a = IsolatedAnswer{{}, std::string("no worker process could be started: ") + e.what()};
    return run;
  }
  const auto budget = std::chrono::duration_cast<Child::Clock::duration>(std::chrono::duration<double>(deadline_seconds));
  auto deadline = Child::Clock::now() + budget;
  std::string buffer;
  std::size_t answered = 0;
  while (answered < count) {
    const Child::Read read = worker->readSome(buffer, deadline);
    std::vector<std::pair<std::uint32_t, IsolatedAnswer>> frames;
    if (!decodeAnswers(buffer, frames)) {
      worker->finish(true);
      run.stop = "its worker process sent an answer that cannot be read";
      return run;
    }
    for (auto& [index, answer] : frames) {
      if (index != answered) {
        worker->finish(true);
        run.stop = "its worker process answered out of turn";
        return run;
      }
      run.answers[answered++] = std::move(answer);
      deadline = Child::Clock::now() + budget;  // each evaluation has the whole deadline
    }
    if (answered == count) break;
    if (read == Child::Read::Late) {
      worker->finish(true);
      std::ostringstream why;
      why << "an evaluation ran past its deadline of " << deadline_seconds << " s in its worker process (killed)";
      run.stop = why.str();
      return run;
    }
    if (read == Child::Read::Closed) {
      run.stop = "its worker process ended while evaluating: " + Child::describe(worker->finish(false));
      return run;
    }
  }
  worker->finish(true);  // it has answered everything and is on its way out
  return run;
}

}  // namespace vantage::core
