#include "runtime/logging.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/base_sink.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>

namespace lvt::runtime {

LogStyle DetectLogStyle(int fd) {
  if (const char* stream = std::getenv("JOURNAL_STREAM")) {
    unsigned long long device = 0;
    unsigned long long inode = 0;
    struct stat info {};
    if (std::sscanf(stream, "%llu:%llu", &device, &inode) == 2 && fstat(fd, &info) == 0 &&
        static_cast<unsigned long long>(info.st_dev) == device &&
        static_cast<unsigned long long>(info.st_ino) == inode) {
      return LogStyle::kJournal;
    }
  }
  const char* term = std::getenv("TERM");
  const bool dumb = term != nullptr && std::string_view(term) == "dumb";
  return isatty(fd) && !dumb && std::getenv("NO_COLOR") == nullptr ? LogStyle::kTerminal
                                                                   : LogStyle::kPlain;
}

int SyslogPriority(spdlog::level::level_enum level) {
  switch (level) {
    case spdlog::level::critical:
      return 2;  // LOG_CRIT
    case spdlog::level::err:
      return 3;  // LOG_ERR
    case spdlog::level::warn:
      return 4;  // LOG_WARNING
    case spdlog::level::info:
      return 6;  // LOG_INFO
    default:
      return 7;  // LOG_DEBUG
  }
}

std::optional<spdlog::level::level_enum> ParseLogLevel(std::string_view text) {
  if (text == "trace") return spdlog::level::trace;
  if (text == "debug") return spdlog::level::debug;
  if (text == "info") return spdlog::level::info;
  if (text == "warn" || text == "warning") return spdlog::level::warn;
  if (text == "error") return spdlog::level::err;
  if (text == "critical") return spdlog::level::critical;
  if (text == "off") return spdlog::level::off;
  return std::nullopt;
}

std::optional<spdlog::level::level_enum> ChooseLogLevel(const std::string& command_line,
                                                        const std::optional<std::string>& config,
                                                        std::string* bad_source) {
  auto pick = [&](std::string_view text,
                  const char* source) -> std::optional<spdlog::level::level_enum> {
    auto level = ParseLogLevel(text);
    if (!level && bad_source != nullptr)
      *bad_source = std::string(source) + " = " + std::string(text);
    return level;
  };
  if (!command_line.empty()) return pick(command_line, "--log-level");
  if (const char* env = std::getenv("LVT_LOG_LEVEL"); env != nullptr && *env != '\0') {
    return pick(env, "LVT_LOG_LEVEL");
  }
  if (config) return pick(*config, "log_level");
  return spdlog::level::info;
}

namespace {

class StreamSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  StreamSink(std::FILE* stream, LogStyle style, LogObserver observer)
      : stream_(stream), style_(style), observer_(std::move(observer)) {}

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    if (observer_) observer_(msg.level);
    spdlog::memory_buf_t formatted;
    formatter_->format(msg, formatted);
    std::string_view text(formatted.data(), formatted.size());
    if (style_ == LogStyle::kJournal) {
      // Every line of a multi-line message needs its own priority prefix for journald.
      const std::string prefix = "<" + std::to_string(SyslogPriority(msg.level)) + ">";
      std::size_t start = 0;
      while (start < text.size()) {
        std::size_t end = text.find('\n', start);
        if (end == std::string_view::npos) end = text.size();
        std::fwrite(prefix.data(), 1, prefix.size(), stream_);
        std::fwrite(text.data() + start, 1, end - start, stream_);
        std::fputc('\n', stream_);
        start = end + 1;
      }
    } else if (style_ == LogStyle::kTerminal && msg.color_range_end > msg.color_range_start) {
      std::fwrite(text.data(), 1, msg.color_range_start, stream_);
      const std::string_view colour = Colour(msg.level);
      std::fwrite(colour.data(), 1, colour.size(), stream_);
      std::fwrite(text.data() + msg.color_range_start,
                  1,
                  msg.color_range_end - msg.color_range_start,
                  stream_);
      std::fputs("\033[0m", stream_);
      std::fwrite(text.data() + msg.color_range_end, 1, text.size() - msg.color_range_end, stream_);
    } else {
      std::fwrite(text.data(), 1, text.size(), stream_);
    }
    // Flush per line: under a pipe (lvt up, journald) a buffered line would arrive late or
    // be lost when the process is killed.
    std::fflush(stream_);
  }
  void flush_() override { std::fflush(stream_); }

 private:
  static std::string_view Colour(spdlog::level::level_enum level) {
    switch (level) {
      case spdlog::level::critical:
        return "\033[1;41m";
      case spdlog::level::err:
        return "\033[1;31m";
      case spdlog::level::warn:
        return "\033[1;33m";
      case spdlog::level::info:
        return "\033[32m";
      default:
        return "\033[36m";
    }
  }

  std::FILE* stream_;
  LogStyle style_;
  LogObserver observer_;
};

}  // namespace

std::shared_ptr<spdlog::logger> MakeLogger(const std::string& name,
                                           std::FILE* stream,
                                           LogStyle style,
                                           spdlog::level::level_enum level,
                                           LogObserver observer) {
  auto sink = std::make_shared<StreamSink>(stream, style, std::move(observer));
  if (style == LogStyle::kJournal) {
    sink->set_pattern("%v");
  } else {
    sink->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  }
  auto logger = std::make_shared<spdlog::logger>(name, std::move(sink));
  logger->set_level(level);
  logger->flush_on(spdlog::level::trace);
  return logger;
}

std::shared_ptr<spdlog::logger> SetupServiceLogging(const std::string& name,
                                                    spdlog::level::level_enum level,
                                                    LogObserver observer) {
  auto logger = MakeLogger(name, stderr, DetectLogStyle(STDERR_FILENO), level, std::move(observer));
  spdlog::set_default_logger(logger);
  return logger;
}

}  // namespace lvt::runtime
