#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <cctype>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "vantage/error.hpp"
#include "vantage/journal.hpp"
#include "vantage/rdf.hpp"

namespace vantage {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
using tcp = boost::asio::ip::tcp;

struct Endpoint {
  std::string host, port, target;
};

// http://host[:port][/path], read by hand: a linear scan, whatever the length (a recursive
// regex engine overflows the stack on long input).
Endpoint parseEndpoint(const std::string& url) {
  auto bad = [&] {
    const std::string shown = url.size() > 200 ? url.substr(0, 200) + "... (" + std::to_string(url.size()) + " characters)" : url;
    return UsageError("endpoint", "SPARQL endpoint '" + shown + "' is not an http://host[:port]/path URL");
  };
  const std::string scheme = "http://";
  if (url.compare(0, scheme.size(), scheme) != 0) throw bad();
  const std::size_t host_begin = scheme.size();
  std::size_t i = host_begin;
  while (i < url.size() && url[i] != '/' && url[i] != ':') ++i;
  if (i == host_begin) throw bad();
  Endpoint e{url.substr(host_begin, i - host_begin), "80", "/"};
  if (i < url.size() && url[i] == ':') {
    const std::size_t port_begin = ++i;
    while (i < url.size() && std::isdigit(static_cast<unsigned char>(url[i]))) ++i;
    if (i == port_begin || i - port_begin > 5 || (i < url.size() && url[i] != '/')) throw bad();
    e.port = url.substr(port_begin, i - port_begin);
  }
  if (i < url.size()) e.target = url.substr(i);
  return e;
}

std::string formEncode(const std::string& s) {
  static const char* hex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') out += static_cast<char>(c);
    else {
      out += '%';
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  return out;
}

// One request, one connection: simple, and nothing to go stale between updates.
std::string post(const Endpoint& e, const std::string& content_type, const std::string& body, const std::string& accept,
                 std::chrono::milliseconds timeout) {
  boost::asio::io_context io;
  beast::tcp_stream stream(io);
  stream.expires_after(timeout);
  tcp::resolver resolver(io);
  stream.connect(resolver.resolve(e.host, e.port));
  http::request<http::string_body> req{http::verb::post, e.target, 11};
  req.set(http::field::host, e.host + ":" + e.port);
  req.set(http::field::content_type, content_type);
  if (!accept.empty()) req.set(http::field::accept, accept);
  req.body() = body;
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(stream, buffer, res);
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  if (res.result_int() < 200 || res.result_int() >= 300) {
    std::string detail = res.body().substr(0, 300);
    throw std::runtime_error("HTTP " + std::to_string(res.result_int()) + ": " + detail);
  }
  return res.body();
}

}  // namespace

struct SparqlMirror::Impl {
  MirrorOptions options;
  Ontology ontology;
  Endpoint endpoint;
  mutable std::mutex mutex;
  std::condition_variable wake, idle;
  std::deque<std::string> queue;  // SPARQL updates, in order
  bool busy = false;              // the front request is being sent
  bool stopping = false;
  std::uint64_t delivered = 0;
  std::string last_error;
  std::thread worker;

  void send(std::string update) {
    if (update.empty()) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      queue.push_back(std::move(update));
    }
    wake.notify_one();
  }

  void run() {
    std::chrono::milliseconds backoff{50};
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      wake.wait(lock, [&] { return stopping || !queue.empty(); });
      if (stopping) return;  // what is still queued is dropped: flush() first to deliver it
      busy = true;
      const std::string update = queue.front();
      lock.unlock();
      std::string error;
      try {
        post(endpoint, "application/sparql-update", update, "", options.timeout);
      } catch (const std::exception& e) {
        error = options.endpoint + ": " + e.what();
      }
      lock.lock();
      busy = false;
      if (error.empty()) {
        queue.pop_front();
        ++delivered;
        last_error.clear();
        backoff = std::chrono::milliseconds{50};
        if (queue.empty()) idle.notify_all();
      } else {
        // Kept at the front: later updates must not overtake it.
        last_error = error;
        idle.notify_all();
        if (wake.wait_for(lock, backoff, [&] { return stopping; })) return;
        backoff = std::min(backoff * 2, std::chrono::milliseconds{2000});
      }
    }
  }
};

SparqlMirror::SparqlMirror(MirrorOptions options, Ontology ontology) : impl_(std::make_shared<Impl>()) {
  impl_->endpoint = parseEndpoint(options.endpoint);
  impl_->options = std::move(options);
  impl_->ontology = std::move(ontology);
  impl_->worker = std::thread([impl = impl_.get()] { impl->run(); });
}

SparqlMirror::~SparqlMirror() {
  // The engine may be gone already: its subscription only holds a weak reference to us.
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->wake.notify_all();
  impl_->worker.join();
}

void SparqlMirror::begin(const std::vector<FactChange>& current) {
  const Ontology& o = impl_->ontology;
  if (impl_->options.clear) {
    const std::string ns = o.graphs;
    impl_->send("DELETE { GRAPH ?g { ?s ?p ?o } } WHERE { GRAPH ?g { ?s ?p ?o } FILTER(STRSTARTS(STR(?g), \"" + ns +
                "\")) }");
  }
  FactUpdate snapshot;
  snapshot.changes = current;
  impl_->send(sparqlUpdate(snapshot, o));
}

std::function<void(const FactUpdate&)> SparqlMirror::updateSink() {
  std::weak_ptr<Impl> weak = impl_;
  return [weak](const FactUpdate& u) {
    if (auto impl = weak.lock()) impl->send(sparqlUpdate(u, impl->ontology));
  };
}

bool SparqlMirror::flush(std::chrono::milliseconds deadline) {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->idle.wait_for(lock, deadline, [&] { return impl_->queue.empty() && !impl_->busy; });
}

std::size_t SparqlMirror::pending() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->queue.size();
}

std::uint64_t SparqlMirror::delivered() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->delivered;
}

std::string SparqlMirror::lastError() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->last_error;
}

std::string SparqlMirror::select(const std::string& query) const {
  try {
    return post(impl_->endpoint, "application/x-www-form-urlencoded", "query=" + formEncode(query),
                "application/sparql-results+json", impl_->options.timeout);
  } catch (const std::exception& e) {
    throw std::runtime_error(impl_->options.endpoint + ": " + e.what());
  }
}

}  // namespace vantage
