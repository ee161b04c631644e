// SPDX-License-Identifier: MIT
// Device listing and selection by index, by name substring (case-insensitive), by $NESS_DEVICE,
// and the error that lists the devices when nothing matches; device lists ("all", "0,0") for
// the commands that run on several devices, refused by the one-device selection.
#include "host/device_selection.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "ness/device.hpp"
#include "ness/error.hpp"

namespace ness {

class DeviceSelection : public ::testing::Test {
 protected:
  void SetUp() override {
    devices_ = ListDevices();
    ASSERT_FALSE(devices_.empty()) << "no OpenCL device: install pocl-opencl-icd";
    if (const char* env = std::getenv("NESS_DEVICE")) saved_env_ = env;
    unsetenv("NESS_DEVICE");
  }
  void TearDown() override {
    if (!saved_env_.empty()) setenv("NESS_DEVICE", saved_env_.c_str(), 1);
  }
  std::vector<DeviceInfo> devices_;
  std::string saved_env_;
};

TEST_F(DeviceSelection, ListsDevicesWithGlobalIndices) {
  for (size_t i = 0; i < devices_.size(); ++i) {
    EXPECT_EQ(devices_[i].index, static_cast<int>(i));
    EXPECT_FALSE(devices_[i].name.empty());
    EXPECT_GT(devices_[i].compute_units, 0);
  }
}

TEST_F(DeviceSelection, DefaultPrefersGpuThenPoclCpu) {
  const DeviceInfo chosen = SelectDevice(DeviceOptions{});
  bool has_gpu = false;
  for (const auto& d : devices_) has_gpu |= d.type == "GPU";
  if (has_gpu) {
    EXPECT_EQ(chosen.type, "GPU");
  } else {
    EXPECT_EQ(chosen.type, "CPU");
  }
}

TEST_F(DeviceSelection, ByIndexAndByNameSubstringIgnoringCase) {
  for (const auto& d : devices_) {
    DeviceOptions by_index;
    by_index.device = std::to_string(d.index);
    EXPECT_EQ(SelectDevice(by_index).index, d.index);
  }
  const DeviceInfo& last = devices_.back();
  DeviceOptions by_name;
  by_name.device = last.name;
  for (auto& c : by_name.device) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  EXPECT_EQ(SelectDevice(by_name).name, last.name);
}

TEST_F(DeviceSelection, EnvironmentVariableIsUsedWhenOptionEmpty) {
  setenv("NESS_DEVICE", std::to_string(devices_.back().index).c_str(), 1);
  EXPECT_EQ(SelectDevice(DeviceOptions{}).index, devices_.back().index);
  DeviceOptions explicit_first;
  explicit_first.device = "0";
  EXPECT_EQ(SelectDevice(explicit_first).index, 0) << "the option overrides the environment";
}

TEST_F(DeviceSelection, UnknownNameListsWhatExists) {
  DeviceOptions options;
  options.device = "nonsense-device-xyz";
  try {
    SelectDevice(options);
    FAIL() << "no exception";
  } catch (const InvalidArgument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("nonsense-device-xyz"), std::string::npos) << what;
    for (const auto& d : devices_) EXPECT_NE(what.find(d.name), std::string::npos) << what;
  }
  options.device = std::to_string(devices_.size());
  EXPECT_THROW(SelectDevice(options), InvalidArgument);
}

TEST_F(DeviceSelection, AllIsEveryDeviceAndAListKeepsOrderAndRepeats) {
  DeviceOptions options;
  options.device = "ALL";
  const auto all = SelectDevices(options);
  ASSERT_EQ(all.size(), devices_.size());
  for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i].index, static_cast<int>(i));
  const std::string last = std::to_string(devices_.back().index);
  options.device = last + ", 0," + last;
  const auto list = SelectDevices(options);
  ASSERT_EQ(list.size(), 3u);
  EXPECT_EQ(list[0].index, devices_.back().index);
  EXPECT_EQ(list[1].index, 0);
  EXPECT_EQ(list[2].index, devices_.back().index);
  options.device = "0";
  ASSERT_EQ(SelectDevices(options).size(), 1u);
  EXPECT_EQ(OptionsFor(options, list[0]).device, last);
  setenv("NESS_DEVICE", "0,0", 1);
  EXPECT_EQ(SelectDevices(DeviceOptions{}).size(), 2u) << "a list from the environment";
}

TEST_F(DeviceSelection, BadDeviceListsAreRefused) {
  for (const std::string bad : {"0,", ",0", "0,,0", "all,0", "0,nonsense-device-xyz"}) {
    DeviceOptions options;
    options.device = bad;
    try {
      SelectDevices(options);
      ADD_FAILURE() << "no exception for '" << bad << "'";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("'" + bad), std::string::npos) << e.what();
    }
  }
  DeviceOptions options;
  options.device = std::to_string(devices_.size()) + ",0";
  EXPECT_THROW(SelectDevices(options), InvalidArgument) << "an index past the devices";
  options.device = "0";
  for (int i = 0; i < kMaxDeviceListEntries; ++i) options.device += ",0";
  EXPECT_THROW(SelectDevices(options), InvalidArgument) << "too many entries";
}

TEST_F(DeviceSelection, OneDeviceSelectionRefusesLists) {
  for (const std::string list : {"all", "0,0"}) {
    DeviceOptions options;
    options.device = list;
    try {
      SelectDevice(options);
      ADD_FAILURE() << "no exception for '" << list << "'";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("names several devices"), std::string::npos) << e.what();
    }
  }
}

}  // namespace ness
