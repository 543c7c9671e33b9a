#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace cairn::cli {

// Each subcommand lives in its own file under app/cli/ and registers itself
// with a file-scope CommandRegistration; main.cc only wires them together.
// A command's callback throws on bad input (cairn::InputError for the user's
// input); main prints the one-line message as "cairn: …" and exits 1.
// A callback that must report another exit code throws CommandExit.

using CommandFactory = std::function<void(CLI::App& root)>;

/// Registers `factory` to add a subcommand to the root app. `order` sorts the
/// help listing (lower first).
struct CommandRegistration {
  CommandRegistration(int order, CommandFactory factory);
};

/// Adds every registered command to `root`, in order.
void AddRegisteredCommands(CLI::App& root);

/// The `cairn bench` group, created on first use; benchmarks of each area add
/// their own subcommand to it (`cairn bench plan`, `cairn bench detect`, …).
CLI::App& BenchGroup(CLI::App& root);

/// For a command that serves until told to stop (`cairn serve`, `cairn robot
/// emulate`): from now on SIGINT and SIGTERM ask it to stop, in order.
void CatchStopSignals();
/// Returns once SIGINT or SIGTERM came (after CatchStopSignals), or after
/// `duration_seconds` when that is > 0.
void WaitForStop(double duration_seconds);

/// Thrown by a command that finished but must exit with `code` (e.g. 2 when a
/// plan was written but is incomplete). The message, if any, is printed.
struct CommandExit {
  int code;
  std::string message;
};

}  // namespace cairn::cli
