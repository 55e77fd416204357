# Modules in dependency order, bottom up (docs/modules.md).
add_subdirectory(core)
add_subdirectory(features)
add_subdirectory(matching)
add_subdirectory(localization)
add_subdirectory(control)
add_subdirectory(route)
add_subdirectory(repeat)
add_subdirectory(sim)
