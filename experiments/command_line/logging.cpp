#include "logging.hpp"

#include <spdlog/sinks/ostream_sink.h>

namespace doggy::experiments {

std::shared_ptr<spdlog::logger> makeCommandLogger(const std::string& name, std::ostream& stream) {
  auto sink = std::make_shared<spdlog::sinks::ostream_sink_mt>(stream, /*force_flush=*/true);
  auto logger = std::make_shared<spdlog::logger>(name, std::move(sink));
  logger->set_pattern("[%H:%M:%S.%e] [%l] %v");
  logger->set_level(spdlog::level::info);
  logger->flush_on(spdlog::level::info);
  return logger;
}

}  // namespace doggy::experiments
