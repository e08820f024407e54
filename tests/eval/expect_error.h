#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

namespace rgbds {

// Runs `function` and returns the rgbds::Error message it throws ("" when it does not throw).
template <typename Function>
std::string ErrorMessage(Function&& function) {
  try {
    function();
  } catch (const Error& error) {
    return error.what();
  }
  return "";
}

}  // namespace rgbds

// EXPECT_ERROR_MENTIONS(statement, "part", ...): expects `statement` to throw rgbds::Error whose
// message contains every one of the parts.
#define EXPECT_ERROR_MENTIONS(statement, ...)                                    \
  do {                                                                           \
    try {                                                                        \
      statement;                                                                 \
      ADD_FAILURE() << "expected rgbds::Error";                                  \
    } catch (const ::rgbds::Error& error) {                                      \
      for (const std::string& part : std::vector<std::string>{__VA_ARGS__}) {    \
        EXPECT_NE(std::string(error.what()).find(part), std::string::npos)       \
            << "message: " << error.what() << "\nexpected to contain: " << part; \
      }                                                                          \
    }                                                                            \
  } while (false)
