#pragma once

#include <string>
#include <string_view>
#include <utility>

namespace retrace {

// What went wrong, coarse enough for a caller to branch on. The message says
// the rest in words a user can act on.
enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // the caller passed something retrace cannot use
  kNotFound,            // a file or an entry does not exist
  kIoError,             // reading or writing failed
  kCorruptData,         // the bytes are there but do not parse
  kFailedPrecondition,  // the call is valid but not in the current state
  kInternal,            // a broken invariant inside retrace; please report it
};

std::string_view StatusCodeName(StatusCode code);

// The outcome of a library call. retrace never throws across its public API
// for bad input and never calls exit(): every component reports through a
// Status inside its result struct.
class Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return {}; }
  static Status InvalidArgument(std::string message) { return {StatusCode::kInvalidArgument, std::move(message)}; }
  static Status NotFound(std::string message) { return {StatusCode::kNotFound, std::move(message)}; }
  static Status IoError(std::string message) { return {StatusCode::kIoError, std::move(message)}; }
  static Status CorruptData(std::string message) { return {StatusCode::kCorruptData, std::move(message)}; }
  static Status FailedPrecondition(std::string message) {
    return {StatusCode::kFailedPrecondition, std::move(message)};
  }
  static Status Internal(std::string message) { return {StatusCode::kInternal, std::move(message)}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "InvalidArgument: image is empty", or "OK".
  std::string ToString() const;

  // Prefixes the message with where it happened ("BRIEF: ..."), keeping the code.
  Status WithContext(std::string_view context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

}  // namespace retrace
