#include "engine/execution/journal.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>

#include "engine/core/error.h"

namespace cairn::execution {
namespace {

using nlohmann::json;

std::string UtcNow() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const long long millis =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char text[96];  // room for any int the compiler cannot rule out
  std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02d:%02d:%02d.%03lldZ", utc.tm_year + 1900,
                utc.tm_mon + 1, utc.tm_mday, utc.tm_hour, utc.tm_min, utc.tm_sec, millis);
  return text;
}

std::string ReadBytes(const std::filesystem::path& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot read the " + what);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

void WriteAll(int fd, const std::string& text, const std::filesystem::path& path) {
  size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(fd, text.data() + written, text.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw EnvironmentError(path.string() +
                             ": cannot append to the journal: " + std::strerror(errno));
    }
    written += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    throw EnvironmentError(path.string() +
                           ": cannot flush the journal to disk: " + std::strerror(errno));
  }
}

}  // namespace

std::string Fingerprint(const std::string& bytes) {
  unsigned long long hash = 0xcbf29ce484222325ULL;
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 0x100000001b3ULL;
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", hash);
  return text;
}

std::string FileFingerprint(const std::filesystem::path& path) {
  return Fingerprint(ReadBytes(path, "file"));
}

json HeaderToJson(const JournalHeader& h) {
  return json{{"schema", kJournalSchema},        {"plan_file", h.plan_file},
              {"plan_hash", h.plan_hash},        {"library", h.library},
              {"library_hash", h.library_hash},  {"robot", h.robot},
              {"measurement", h.measurement},    {"seed", h.seed},
              {"approval_mode", h.approval_mode}};
}

JournalHeader HeaderFromJson(const json& j, const std::string& source) {
  if (!j.is_object() || j.value("schema", "") != kJournalSchema) {
    throw InputError(source + ": not an execution journal (its first line is no " + kJournalSchema +
                     " header)");
  }
  try {
    JournalHeader h;
    h.plan_file = j.at("plan_file").get<std::string>();
    h.plan_hash = j.at("plan_hash").get<std::string>();
    h.library = j.at("library").get<std::string>();
    h.library_hash = j.at("library_hash").get<std::string>();
    h.robot = j.at("robot").get<std::string>();
    h.measurement = j.at("measurement").get<std::string>();
    // nlohmann converts a float to an integer type unchecked (undefined
    // behaviour past its range: found by fuzzing); the seed must be one.
    if (!j.at("seed").is_number_unsigned()) {
      throw InputError(source + ": malformed journal header: 'seed' must be a whole number >= 0");
    }
    h.seed = j.at("seed").get<unsigned long long>();
    h.approval_mode = j.at("approval_mode").get<std::string>();
    return h;
  } catch (const json::exception& error) {
    throw InputError(source + ": malformed journal header: " + error.what());
  }
}

JournalWriter::JournalWriter(std::filesystem::path path, int fd, long long next_seq)
    : path_(std::move(path)), fd_(fd), next_seq_(next_seq) {}

JournalWriter::JournalWriter(JournalWriter&& other) noexcept
    : path_(std::move(other.path_)), fd_(other.fd_), next_seq_(other.next_seq_) {
  other.fd_ = -1;
}

JournalWriter& JournalWriter::operator=(JournalWriter&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = other.fd_;
    next_seq_ = other.next_seq_;
    other.fd_ = -1;
  }
  return *this;
}

JournalWriter::~JournalWriter() {
  if (fd_ >= 0) ::close(fd_);
}

JournalWriter JournalWriter::Create(const std::filesystem::path& path,
                                    const JournalHeader& header) {
  // The journal appears whole, header included, or not at all: the header
  // goes to a temporary file that is then linked into place (link fails
  // when a journal is already there), so a crash never leaves an empty one.
  const std::filesystem::path temporary = path.string() + ".new";
  const int fd =
      ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw InputError(path.string() + ": cannot create the journal: " + std::strerror(errno));
  }
  JournalWriter writer(path, fd, 1);
  WriteAll(fd, HeaderToJson(header).dump() + "\n", path);
  if (::link(temporary.c_str(), path.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    if (error == EEXIST) {
      throw InputError(path.string() +
                       ": a journal is already there (resume it with --resume, or remove it)");
    }
    throw InputError(path.string() + ": cannot create the journal: " + std::strerror(error));
  }
  ::unlink(temporary.c_str());
  // The new directory entry must survive a power loss too.
  const int dir = ::open(path.parent_path().empty() ? "." : path.parent_path().c_str(),
                         O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir >= 0) {
    ::fsync(dir);
    ::close(dir);
  }
  return writer;
}

JournalWriter JournalWriter::Continue(const std::filesystem::path& path) {
  const std::string bytes = ReadBytes(path, "journal");
  long long lines = 0;
  for (char c : bytes) lines += c == '\n';
  const size_t whole = bytes.rfind('\n') == std::string::npos ? 0 : bytes.rfind('\n') + 1;
  bool complete_tail = false;  // the last entry was written whole, only its newline is missing
  if (whole < bytes.size()) {
    complete_tail = json::accept(bytes.substr(whole));
    if (!complete_tail) std::filesystem::resize_file(path, whole);  // drop the cut line
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd < 0) {
    throw InputError(path.string() +
                     ": cannot open the journal to append: " + std::strerror(errno));
  }
  if (complete_tail) {
    WriteAll(fd, "\n", path);
    ++lines;
  }
  return JournalWriter(path, fd, lines);
}

void JournalWriter::Append(json entry) {
  entry["seq"] = next_seq_++;
  entry["time"] = UtcNow();
  WriteAll(fd_, entry.dump() + "\n", path_);
}

JournalReplay ReadJournal(const std::filesystem::path& path) {
  const std::string source = path.string();
  const std::string bytes = ReadBytes(path, "journal");
  if (bytes.empty()) throw InputError(source + ": the journal is empty");
  JournalReplay replay;
  size_t begin = 0;
  int line = 0;
  while (begin < bytes.size()) {
    const size_t end = bytes.find('\n', begin);
    const bool cut = end == std::string::npos;  // no newline: the write never finished
    const std::string text = bytes.substr(begin, cut ? std::string::npos : end - begin);
    ++line;
    json value;
    try {
      value = json::parse(text);
    } catch (const json::exception&) {
      if (cut && line > 1) {
        replay.warning = source + ": line " + std::to_string(line) +
                         " was cut mid-write (power loss?) and is dropped";
        break;
      }
      throw InputError(source + ": line " + std::to_string(line) + " is not valid JSON");
    }
    if (line == 1) {
      replay.header = HeaderFromJson(value, source);
    } else {
      if (!value.is_object() || !value.contains("event")) {
        throw InputError(source + ": line " + std::to_string(line) + " is no journal entry");
      }
      replay.entries.push_back(std::move(value));
    }
    if (cut) break;
    begin = end + 1;
  }
  return replay;
}

}  // namespace cairn::execution
