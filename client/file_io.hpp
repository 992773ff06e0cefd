// The client's files read and written whole, with errors that say why:
// "cannot read PATH: No such file or directory" (the errno text), and the
// position of a JSON syntax error as LINE:COLUMN.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace fflight::client {

// Throws std::runtime_error "cannot read PATH: <strerror(errno)>" unless PATH can be opened for
// reading and is not a directory.
void check_readable(const std::string& path);
// The file's bytes; throws std::runtime_error "cannot read PATH: <reason>".
std::string read_whole_file(const std::string& path);
// Replaces the file with `bytes`; throws std::runtime_error "cannot write PATH: <reason>".
void write_whole_file(const std::string& path, std::string_view bytes);

// The byte offset of the first JSON syntax error in `text` (RFC 8259: one value, whitespace
// around it), or nothing when it is well-formed.
std::optional<std::size_t> json_syntax_error(std::string_view text);
// "LINE:COLUMN" of byte `offset` in `text`, both from 1; the column counts bytes.
std::string line_column(std::string_view text, std::size_t offset);

}  // namespace fflight::client
