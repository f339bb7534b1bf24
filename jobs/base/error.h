// One error type for everything a user can cause or meet, carrying a sysexits-style exit code.
// Messages are one line: "<file>: <where>: <what was expected>".
#pragma once

#include <stdexcept>
#include <string>

namespace prosody::jobs {

enum class Exit : int {
  Ok = 0,
  Usage = 64,        // EX_USAGE: bad command line
  DataErr = 65,      // EX_DATAERR: input file exists but is malformed
  NoInput = 66,      // EX_NOINPUT: input file missing or unreadable
  Unavailable = 69,  // EX_UNAVAILABLE: a needed program (espeak-ng) is missing
  Software = 70,     // EX_SOFTWARE: internal error, a bug
  IoErr = 74,        // EX_IOERR: cannot write output
  TempFail = 75,     // EX_TEMPFAIL: worth retrying (device lost)
};

class Error : public std::runtime_error {
 public:
  Error(Exit code, const std::string& message) : std::runtime_error(message), code_(code) {}
  Exit code() const { return code_; }

 private:
  Exit code_;
};

// "<file>: <detail>" as a DataErr.
[[noreturn]] inline void badData(const std::string& file, const std::string& detail) {
  throw Error(Exit::DataErr, file + ": " + detail);
}

}  // namespace prosody::jobs
