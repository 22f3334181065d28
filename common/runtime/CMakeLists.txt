# lvt::runtime: what every service process needs around its own work (lab config, command
# line, logging, metrics, systemd notify, shutdown) and the process supervisor of `lvt up`.
lvt_add_library(NAME runtime
  SOURCES
    logging.cpp
    metrics.cpp
    number_option.cpp
    service.cpp
    shutdown.cpp
    subprocess.cpp
    supervisor.cpp
    systemd_notify.cpp
  PUBLIC_LIBS
    lvt::dds
    lvt::config
    Eigen3::Eigen
    spdlog::spdlog
    prometheus-cpp::pull
    tomlplusplus::tomlplusplus
    CLI11::CLI11
    Threads::Threads
  PRIVATE_LIBS
    PkgConfig::SYSTEMD)
# ServiceStatus.version and lvt_service_info{version} default to the project version.
set_source_files_properties(service.cpp PROPERTIES
  COMPILE_DEFINITIONS "LVT_PROJECT_VERSION=\"${PROJECT_VERSION}\"")
