# The core library: scene model, validation, codec, CPU reference, OpenCL
# engine, dispatcher and the transport-free request handler.
add_library(fflight_core STATIC
    src/access_token.cpp
    src/benchmark_scene.cpp
    src/binary_frame.cpp
    src/codec_json_read.cpp
    src/codec_json_write.cpp
    src/codec_names.cpp
    src/codec_peek.cpp
    src/codec_report_encode.cpp
    src/codec_request_decode.cpp
    src/codec_request_encode.cpp
    src/codec_response_decode.cpp
    src/codec_response_encode.cpp
    src/codec_scene_read.cpp
    src/compare.cpp
    src/random_scene.cpp
    src/dispatcher.cpp
    src/dispatcher_schedule.cpp
    src/frame_reader.cpp
    src/geometry.cpp
    src/host_buffer.cpp
    src/json_bulk.cpp
    src/kernel_arguments.cpp
    src/kernel_records.cpp
    src/kernel_sources.cpp
    src/opencl.cpp
    src/opencl_device.cpp
    src/opencl_devices.cpp
    src/opencl_engine.cpp
    src/opencl_options.cpp
    src/program_cache.cpp
    src/reference.cpp
    src/reference_backend.cpp
    src/request_handler.cpp
    src/response_skimmer.cpp
    src/scene.cpp
    src/units.cpp
    src/validate.cpp
    $<TARGET_OBJECTS:fflight_kernels>)
target_include_directories(fflight_core PUBLIC include)
# FFLIGHT_VERSION: the project VERSION, read through fflight/version.hpp.
target_compile_definitions(fflight_core PUBLIC CL_TARGET_OPENCL_VERSION=300 FFLIGHT_VERSION="${PROJECT_VERSION}")
target_link_libraries(fflight_core
    PUBLIC glm::glm OpenCL::OpenCL Threads::Threads
    PRIVATE fflight_kernel_layout nlohmann_json::nlohmann_json simdjson::simdjson fflight_warnings)
