#pragma once

// The execution journal: every transition of every placement, appended as
// one JSON object per line (JSON Lines) and flushed to disk (fsync) before
// the executor goes on, so that after a crash or a power loss the journal
// says what was approved, by whom and when, what the robot was told, what
// was measured and why something failed — and `cairn execute --resume` can
// reconcile it with a fresh measurement of the cell (docs/execution.md).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cairn::execution {

/// The schema tag of a journal's first line.
inline constexpr const char* kJournalSchema = "cairn.journal/1";

/// What a journal was written for: resuming with anything else is refused.
struct JournalHeader {
  std::string plan_file;     ///< as given on the command line
  std::string plan_hash;     ///< FNV-1a of the plan (or project) file's bytes when it was approved
  std::string library;       ///< library folder, as given
  std::string library_hash;  ///< FNV-1a of the plan's stones as the library describes them
  std::string robot;         ///< driver name ("sim", "ur://host")
  std::string measurement;   ///< sensor name
  unsigned long long seed = 0;
  std::string approval_mode;  ///< "each" or "all"
};

/// A journal read back.
struct JournalReplay {
  JournalHeader header;
  std::vector<nlohmann::json> entries;  ///< every line after the header, in order
  /// Non-empty when the last line was cut mid-write and dropped: the warning
  /// to show ("<file>: line N was cut mid-write (power loss?) and is dropped").
  std::string warning;
};

/// 64-bit FNV-1a of `bytes` as 16 hex digits: the fingerprint of plans,
/// libraries and measured states in approvals and journals.
std::string Fingerprint(const std::string& bytes);
/// Fingerprint of a file's bytes. @throws InputError naming an unreadable file.
std::string FileFingerprint(const std::filesystem::path& path);

/// Appends to a journal file; each Append is on disk when it returns.
class JournalWriter {
 public:
  /// Creates `path` with `header` as its first line.
  /// @throws InputError when the file exists (resume it, or remove it) or
  ///   cannot be written.
  static JournalWriter Create(const std::filesystem::path& path, const JournalHeader& header);
  /// Opens an existing journal for appending (after ReadJournal). When the
  /// last line was cut, the file is first truncated to its last whole line.
  /// @throws InputError when it cannot be opened.
  static JournalWriter Continue(const std::filesystem::path& path);
  JournalWriter(JournalWriter&& other) noexcept;
  JournalWriter& operator=(JournalWriter&& other) noexcept;
  JournalWriter(const JournalWriter&) = delete;
  JournalWriter& operator=(const JournalWriter&) = delete;
  ~JournalWriter();

  /// Writes `entry` (with "seq" and a UTC "time" added) as one line, then
  /// fsyncs. @throws EnvironmentError when the disk refuses.
  void Append(nlohmann::json entry);
  const std::filesystem::path& path() const { return path_; }

 private:
  JournalWriter(std::filesystem::path path, int fd, long long next_seq);
  std::filesystem::path path_;
  int fd_ = -1;
  long long next_seq_ = 0;
};

/// Reads a journal. A last line without its newline that is not valid JSON
/// is dropped with a warning (a write cut by a crash); any other bad line is
/// an error.
/// @throws InputError "<file>: …" when it cannot be read, is empty, its first
///   line is not a cairn.journal/1 header, or a line in the middle is broken.
JournalReplay ReadJournal(const std::filesystem::path& path);

/// The header as JSON and back (the first line of a journal).
nlohmann::json HeaderToJson(const JournalHeader& header);
JournalHeader HeaderFromJson(const nlohmann::json& json, const std::string& source);

}  // namespace cairn::execution
