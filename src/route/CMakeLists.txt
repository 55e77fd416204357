find_package(SQLite3 REQUIRED)

retrace_add_module(route
  SOURCES route_store.cc route_reader.cc route_schema.cc route_lock.cc record_checksum.cc route_loader.cc brightness.cc feature_codec.cc index_codec.cc sqlite.cc teach_recorder.cc
  DEPS retrace::heading retrace::localization retrace::matching retrace::features retrace::core
  PRIVATE_DEPS SQLite::SQLite3 PkgConfig::XXHASH opencv_imgproc)

if(RETRACE_BUILD_TESTS)
  retrace_add_test(route_test
    SOURCES route_store_test.cc route_loader_test.cc teach_recorder_test.cc ../testing/test_data.cc ../testing/synthetic_flight.cc
    DEPS retrace::route SQLite::SQLite3 opencv_imgproc opencv_imgcodecs)
endif()
