// Service logging: spdlog to stderr, one line per message, in the form the reader needs.
// - Under journald (stderr is the stream named by JOURNAL_STREAM) every line starts with a
//   `<N>` syslog priority (sd-daemon(3)) and carries no timestamp: the journal adds its own.
// - On a terminal: timestamp, level in colour, message.
// - Otherwise (a pipe, e.g. under `lvt up`, or a file): the terminal form without colour.
// A service never prints its own name: journald, `lvt up` and the operator already know it.
#pragma once

#include <spdlog/spdlog.h>

#include <cstdio>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace lvt::runtime {

enum class LogStyle { kTerminal, kPlain, kJournal };

// Chooses the style for file descriptor `fd` from isatty() and JOURNAL_STREAM ("dev:inode",
// compared with fstat(fd) as systemd.exec(5) recommends, so a child whose stderr was
// redirected does not keep the journal form it inherited).
LogStyle DetectLogStyle(int fd);

// syslog priority of a spdlog level (debug and trace are both 7 = LOG_DEBUG).
int SyslogPriority(spdlog::level::level_enum level);

// Parses trace|debug|info|warn|error|critical|off; nullopt for anything else.
std::optional<spdlog::level::level_enum> ParseLogLevel(std::string_view text);

// The level a service runs at: command line, else LVT_LOG_LEVEL, else the config's
// log_level, else info. Returns nullopt (and sets *bad_source) when a given value is invalid.
std::optional<spdlog::level::level_enum> ChooseLogLevel(const std::string& command_line,
                                                        const std::optional<std::string>& config,
                                                        std::string* bad_source);

// Called for every message at or above the logger level (used to count log lines by level
// in metrics, so warnings show on a dashboard).
using LogObserver = std::function<void(spdlog::level::level_enum)>;

// Makes a logger writing to `stream` in `style`. The logger is not registered globally.
std::shared_ptr<spdlog::logger> MakeLogger(const std::string& name,
                                           std::FILE* stream,
                                           LogStyle style,
                                           spdlog::level::level_enum level,
                                           LogObserver observer = nullptr);

// MakeLogger on stderr with the detected style, installed as spdlog's default logger so
// spdlog::info(...) anywhere in the process goes through it.
std::shared_ptr<spdlog::logger> SetupServiceLogging(const std::string& name,
                                                    spdlog::level::level_enum level,
                                                    LogObserver observer = nullptr);

}  // namespace lvt::runtime
