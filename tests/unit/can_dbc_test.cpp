// The codec's protocol table (firmware_bridge/core/protocol.cpp) against the DBC, signal by
// signal (start bit, length, byte order, sign, factor, offset, range, unit), with the message
// attributes (identifier, length, CAN FD, E2E data ID, cycle time, sender); and
// docs/can-protocol.md's signal table against the DBC. Plus the CRC's standard check value.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "firmware_bridge/core/e2e.h"
#include "firmware_bridge/core/protocol.h"

using namespace echosight::can;

namespace {

struct DbcSignal {
  std::string name;
  int start = 0, length = 0;
  bool little_endian = true, is_signed = false;
  double factor = 1, offset = 0, min = 0, max = 0;
  std::string unit;
};
struct DbcMessage {
  std::uint32_t id = 0;
  std::string name, sender;
  int len = 0;
  std::vector<DbcSignal> signals;
  std::map<std::string, long long> attrs;
};

// A DBC reader for what the format needs here: BO_, SG_, BA_ on messages.
std::map<std::uint32_t, DbcMessage> parse_dbc(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in.good()) << path;
  std::map<std::uint32_t, DbcMessage> out;
  const std::regex bo(R"(^BO_ (\d+) (\w+) ?: (\d+) (\w+)\s*$)");
  const std::regex sg(
      R"(^\s+SG_ (\w+) : (\d+)\|(\d+)@([01])([+-]) \(([^,]+),([^)]+)\) \[([^|]+)\|([^\]]+)\] \"([^\"]*)\" .*$)");
  const std::regex ba(R"(^BA_ \"(\w+)\" BO_ (\d+) (-?\d+);\s*$)");
  std::string line;
  DbcMessage* cur = nullptr;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    std::smatch m;
    if (std::regex_match(line, m, bo)) {
      const auto id = static_cast<std::uint32_t>(std::stoul(m[1]));
      cur = &out[id];
      cur->id = id;
      cur->name = m[2];
      cur->len = std::stoi(m[3]);
      cur->sender = m[4];
    } else if (std::regex_match(line, m, sg)) {
      EXPECT_NE(cur, nullptr) << "SG_ outside a BO_ at line " << lineno;
      if (!cur) continue;
      DbcSignal s;
      s.name = m[1];
      s.start = std::stoi(m[2]);
      s.length = std::stoi(m[3]);
      s.little_endian = m[4] == "1";
      s.is_signed = m[5] == "-";
      s.factor = std::stod(m[6]);
      s.offset = std::stod(m[7]);
      s.min = std::stod(m[8]);
      s.max = std::stod(m[9]);
      s.unit = m[10];
      cur->signals.push_back(s);
    } else if (std::regex_match(line, m, ba)) {
      out[static_cast<std::uint32_t>(std::stoul(m[2]))].attrs[m[1]] = std::stoll(m[3]);
    } else if (line.rfind(" SG_", 0) == 0) {
      ADD_FAILURE() << "unparsed SG_ line " << lineno << ": " << line;
    }
  }
  return out;
}

const std::string kDbc =
    std::string(ECHOSIGHT_SOURCE_DIR) + "/firmware_bridge/echosight_bridge.dbc";

}  // namespace

TEST(CanDbc, CodecTableAgreesWithTheDbcOnEverySignal) {
  const auto dbc = parse_dbc(kDbc);
  ASSERT_EQ(static_cast<int>(dbc.size()), message_count()) << "messages in the DBC vs the codec";
  int signals = 0;
  for (const auto& [id, dm] : dbc) {
    const MessageDef* m = find_message(id);
    ASSERT_NE(m, nullptr) << dm.name << " (0x" << std::hex << id << ") is not in the codec";
    EXPECT_EQ(dm.name, m->name);
    EXPECT_EQ(dm.len, m->len) << dm.name;
    EXPECT_EQ(dm.sender, m->sender) << dm.name;
    EXPECT_EQ(dm.attrs.count("E2EDataId") ? dm.attrs.at("E2EDataId") : -1, m->data_id) << dm.name;
    EXPECT_EQ(dm.attrs.count("GenMsgCycleTime") ? dm.attrs.at("GenMsgCycleTime") : 0, m->cycle_ms)
        << dm.name;
    const bool fd = dm.attrs.count("VFrameFormat") && dm.attrs.at("VFrameFormat") == 14;
    EXPECT_EQ(fd, m->fd) << dm.name;
    ASSERT_EQ(static_cast<int>(dm.signals.size()), m->signal_count) << dm.name;
    for (int i = 0; i < m->signal_count; ++i) {
      const DbcSignal& d = dm.signals[i];
      const SignalDef& s = m->signals[i];
      SCOPED_TRACE(dm.name + "." + d.name);
      EXPECT_EQ(d.name, s.name);
      EXPECT_EQ(d.start, s.start_bit);
      EXPECT_EQ(d.length, s.length);
      EXPECT_EQ(d.little_endian, s.little_endian);
      EXPECT_EQ(d.is_signed, s.is_signed);
      EXPECT_DOUBLE_EQ(d.factor, s.factor);
      EXPECT_DOUBLE_EQ(d.offset, s.offset);
      EXPECT_DOUBLE_EQ(d.min, s.min);
      EXPECT_DOUBLE_EQ(d.max, s.max);
      EXPECT_EQ(d.unit, s.unit);
      EXPECT_LE(d.start + d.length, dm.len * 8) << "signal runs past the payload";
      ++signals;
    }
    // No two signals share a bit.
    std::vector<int> used(static_cast<std::size_t>(dm.len * 8), 0);
    for (const DbcSignal& d : dm.signals)
      for (int b = d.start; b < d.start + d.length && b < dm.len * 8; ++b)
        EXPECT_EQ(used[static_cast<std::size_t>(b)]++, 0)
            << dm.name << " bit " << b << " used twice";
  }
  EXPECT_GT(signals, 40);
}

TEST(CanDbc, DocTableMatchesDbc) {
  const auto dbc = parse_dbc(kDbc);
  std::ifstream in(std::string(ECHOSIGHT_SOURCE_DIR) + "/docs/can-protocol.md");
  ASSERT_TRUE(in.good());
  // | message | ID | signal | start bit | bits | sign | factor | offset | min | max | unit |
  const std::regex row(
      R"(^\| (\w+) \| 0x([0-9A-F]+) \| (\w+) \| (\d+) \| (\d+) \| (signed|unsigned) \| ([^|]+) \| ([^|]+) \| ([^|]+) \| ([^|]+) \| ([^|]*)\|\s*$)");
  std::string line;
  int rows = 0;
  std::map<std::string, int> seen;
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_match(line, m, row)) continue;
    ++rows;
    const auto id = static_cast<std::uint32_t>(std::stoul(m[2], nullptr, 16));
    ASSERT_TRUE(dbc.count(id)) << line;
    const DbcMessage& dm = dbc.at(id);
    EXPECT_EQ(dm.name, m[1].str()) << line;
    const DbcSignal* s = nullptr;
    for (const auto& d : dm.signals)
      if (d.name == m[3].str()) s = &d;
    ASSERT_NE(s, nullptr) << "doc row names a signal the DBC lacks: " << line;
    ++seen[dm.name + "." + s->name];
    EXPECT_EQ(std::stoi(m[4]), s->start) << line;
    EXPECT_EQ(std::stoi(m[5]), s->length) << line;
    EXPECT_EQ(m[6] == "signed", s->is_signed) << line;
    EXPECT_DOUBLE_EQ(std::stod(m[7]), s->factor) << line;
    EXPECT_DOUBLE_EQ(std::stod(m[8]), s->offset) << line;
    EXPECT_DOUBLE_EQ(std::stod(m[9]), s->min) << line;
    EXPECT_DOUBLE_EQ(std::stod(m[10]), s->max) << line;
    std::string unit = m[11];
    while (!unit.empty() && unit.back() == ' ') unit.pop_back();
    while (!unit.empty() && unit.front() == ' ') unit.erase(0, 1);
    EXPECT_EQ(unit, s->unit) << line;
  }
  int total = 0;
  for (const auto& [id, dm] : dbc)
    for (const auto& s : dm.signals) {
      ++total;
      EXPECT_EQ(seen[dm.name + "." + s.name], 1) << dm.name << "." << s.name << " rows in the doc";
    }
  EXPECT_EQ(rows, total);
}

TEST(CanE2e, Crc8SaeJ1850CheckValueAndProfileOneStyleChecks) {
  const char* check = "123456789";
  EXPECT_EQ(crc8_sae_j1850(reinterpret_cast<const std::uint8_t*>(check), 9) ^ 0xFF, 0x4B);
  std::uint8_t d[8] = {0, 0, 1, 2, 3, 4, 5, 6};
  E2eChecker rx;
  int lost = 0;
  for (int c = 0; c < 40; ++c) {
    e2e_protect(0x4E10, static_cast<std::uint8_t>(c), d, 8);
    EXPECT_EQ(e2e_counter(d), c % 15);
    EXPECT_EQ(rx.check(0x4E10, d, 8, &lost), E2eStatus::kOk) << c;
  }
  EXPECT_EQ(rx.check(0x4E10, d, 8, &lost), E2eStatus::kRepeated);
  e2e_protect(0x4E10, static_cast<std::uint8_t>(40 + 3), d, 8);
  EXPECT_EQ(rx.check(0x4E10, d, 8, &lost), E2eStatus::kWrongSequence);
  EXPECT_EQ(lost, 3);  // 40, 41, 42 missing after 39
  // The data ID is in the CRC: the same bytes under another message's ID fail.
  EXPECT_EQ(rx.check(0x4E11, d, 8, &lost), E2eStatus::kBadCrc);
  // Any single bit flip fails.
  for (int bit = 8; bit < 64; ++bit) {
    std::uint8_t e[8];
    std::copy(d, d + 8, e);
    e[bit / 8] ^= static_cast<std::uint8_t>(1 << (bit % 8));
    E2eChecker fresh;
    EXPECT_EQ(fresh.check(0x4E10, e, 8, &lost), E2eStatus::kBadCrc) << bit;
  }
}

TEST(CanCodec, EverySignalRoundTripsWithinHalfAStep) {
  std::uint64_t rng = 42;
  auto uniform = [&rng] {
    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(rng >> 11) / 9007199254740992.0;
  };
  for (int i = 0; i < message_count(); ++i) {
    const MessageDef& m = message_at(i);
    for (int trial = 0; trial < 200; ++trial) {
      std::uint8_t data[64] = {};
      double want[16];
      for (int k = 0; k < m.signal_count; ++k) {
        const SignalDef& s = m.signals[k];
        double v = s.min + uniform() * (s.max - s.min);
        if (trial == 0) v = s.min;
        if (trial == 1) v = s.max;
        if (s.factor == 1) v = std::floor(v);
        want[k] = v;
        EXPECT_TRUE(set_physical(data, s, v)) << m.name << "." << s.name << " " << v;
      }
      for (int k = 0; k < m.signal_count; ++k) {
        const SignalDef& s = m.signals[k];
        // A range end past the raw range (+1 in 2^-23 steps) reads back as the largest raw.
        const double top =
            (s.is_signed ? std::ldexp(1.0, s.length - 1) - 1 : std::ldexp(1.0, s.length) - 1) *
                s.factor +
            s.offset;
        EXPECT_NEAR(get_physical(data, s), std::min(want[k], top),
                    s.factor * 0.5 + 1e-12 * std::fabs(want[k]))
            << m.name << "." << s.name;
      }
    }
  }
  // Out of range is reported and clamped.
  const MessageDef& xy = *find_message(id::kPosePosXY);
  std::uint8_t d[8] = {};
  EXPECT_FALSE(set_physical(d, xy.signals[sig::kFirst], 5.0));
  EXPECT_FALSE(in_range(xy.signals[sig::kFirst], get_physical(d, xy.signals[sig::kFirst])));
  EXPECT_FALSE(set_physical(d, xy.signals[sig::kFirst], NAN));
}
