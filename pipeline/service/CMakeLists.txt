# systemd integration of echosightd (issue #5; docs/operations.md): sd_notify READY / WATCHDOG.
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
echosight_layer_library(service)
target_link_libraries(echosight_service PUBLIC PkgConfig::LIBSYSTEMD)
