#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "rgbds/core/error.h"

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
