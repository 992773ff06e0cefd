# fflightd: the daemon (Boost.Asio coroutines, Beast for /metrics).
add_library(fflight_server_lib STATIC
    backend_factory.cpp
    config.cpp
    log.cpp
    metrics.cpp
    metrics_http.cpp
    ordered_output.cpp
    read_buffer.cpp
    response_writer.cpp
    server.cpp
    session.cpp
    session_drain.cpp
    stdin_buffer.cpp
    stdio_session.cpp
    tls_context.cpp
    watchdog.cpp)
target_include_directories(fflight_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(OpenSSL 3 REQUIRED)
target_link_libraries(fflight_server_lib PUBLIC fflight_core Boost::headers OpenSSL::SSL OpenSSL::Crypto PRIVATE fflight_warnings)
target_compile_definitions(fflight_server_lib PUBLIC BOOST_ASIO_NO_DEPRECATED)
# Most of these files include Boost.Asio's coroutine, socket, timer and SSL
# headers; GCC took about 10 s of each file's compile to parse them
# (server.cpp: 12 s of its 41 s parsing, 10 s of that in the headers).
if(FFLIGHT_PCH)
  target_precompile_headers(fflight_server_lib PRIVATE
    <boost/asio/as_tuple.hpp> <boost/asio/awaitable.hpp> <boost/asio/co_spawn.hpp> <boost/asio/detached.hpp>
    <boost/asio/experimental/awaitable_operators.hpp> <boost/asio/ip/tcp.hpp> <boost/asio/post.hpp>
    <boost/asio/ssl/stream.hpp> <boost/asio/steady_timer.hpp> <boost/asio/strand.hpp>
    <boost/asio/use_awaitable.hpp> <boost/asio/write.hpp>
    <algorithm> <atomic> <chrono> <cstdint> <functional> <memory> <mutex> <string> <string_view> <vector>)
endif()

add_executable(fflightd main.cpp huge_pages.cpp)
target_link_libraries(fflightd PRIVATE fflight_server_lib fflight_warnings)
install(TARGETS fflightd RUNTIME DESTINATION bin)
