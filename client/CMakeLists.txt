# fflight: the command-line client. Its pieces other than main() live in fflight_client_lib so
# the tests can link them.
find_package(assimp REQUIRED)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL 3 REQUIRED)

add_library(fflight_client_lib STATIC
    arrival_schedule.cpp
    bench_cmd.cpp
    bench_progress.cpp
    bench_report.cpp
    bench_verdict.cpp
    command_line.cpp
    connection.cpp
    default_scene.cpp
    demo_mesh.cpp
    file_io.cpp
    hdr_log.cpp
    health_cmd.cpp
    histogram.cpp
    job_builder.cpp
    job_mix.cpp
    light_cmd.cpp
    spread.cpp
    load_generator.cpp
    mesh_io.cpp
    picture.cpp
    plot.cpp
    ply.cpp
    progress.cpp
    rate_sweep.cpp
    reply_reader.cpp
    scene_file.cpp
    report_cmd.cpp
    request_template.cpp
    server_limits.cpp
    tls_client.cpp
    verify_cmd.cpp
    vertex_normals.cpp)
target_include_directories(fflight_client_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(fflight_client_lib
    PUBLIC fflight_core Boost::headers OpenSSL::SSL OpenSSL::Crypto
    PRIVATE assimp::assimp PNG::PNG ZLIB::ZLIB nlohmann_json::nlohmann_json fflight_warnings)
target_compile_definitions(fflight_client_lib PUBLIC BOOST_ASIO_NO_DEPRECATED)

add_executable(fflight main.cpp)
target_link_libraries(fflight PRIVATE fflight_client_lib fflight_warnings)
install(TARGETS fflight RUNTIME DESTINATION bin)
