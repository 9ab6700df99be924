#include "hokuyo/scip_decoder.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace forklift::hokuyo::scip {
namespace {

std::string enc(std::uint32_t value, std::size_t width) {
  std::string s(width, '?');
  EXPECT_TRUE(encode_value(value, {s.data(), s.size()}));
  return s;
}

// A data reply built from the reference page's rules: 64 characters + checksum per line.
std::string data_reply(const std::string& echo, std::uint32_t ts, const std::string& data,
                       const std::string& eol = "\n") {
  std::string out = echo + eol + "99b" + eol + enc(ts, 4) + checksum(enc(ts, 4)) + eol;
  for (std::size_t pos = 0; pos < data.size(); pos += 64) {
    const std::string chunk = data.substr(pos, 64);
    out += chunk + checksum(chunk) + eol;
  }
  return out + eol;
}

std::string full_md_data(std::size_t steps, bool intensity) {
  std::string data;
  for (std::size_t i = 0; i < steps; ++i) {
    data += enc(static_cast<std::uint32_t>(100 + i * 17 % 30000), 3);
    if (intensity) data += enc(static_cast<std::uint32_t>(i * 5), 3);
  }
  return data;
}

struct Feeder {
  Decoder decoder;
  std::unique_ptr<Scan> scan = std::make_unique<Scan>();
  std::vector<Event> events;
  std::vector<std::pair<std::string, std::string>> params;
  std::vector<std::uint32_t> timestamps;
  std::vector<Status> statuses;

  Feeder() { decoder.set_scan_target(scan.get()); }
  void feed(const std::string& bytes) {
    for (char c : bytes) {
      const Event e = decoder.feed(static_cast<std::uint8_t>(c));
      if (e == Event::kNone) continue;
      events.push_back(e);
      if (e == Event::kParameter) params.emplace_back(decoder.key(), decoder.value());
      if (e == Event::kTimestamp) timestamps.push_back(decoder.timestamp());
      if (e == Event::kStatus) statuses.push_back(decoder.status());
    }
  }
  [[nodiscard]] int count(Event e) const {
    return static_cast<int>(std::count(events.begin(), events.end(), e));
  }
};

TEST(ScipDecoder, GoldenMdAckAndScan) {
  Feeder f;
  f.feed("MD0000000200001\n00P\n\n");
  ASSERT_EQ(f.events, (std::vector<Event>{Event::kEcho, Event::kStatus, Event::kReplyEnd}));
  EXPECT_EQ(f.decoder.echo().command, Command::kMD);
  EXPECT_EQ(f.decoder.echo().request.scans, 1);
  EXPECT_EQ(f.statuses.back(), Status::kOk);
  f.events.clear();
  f.feed("MD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n\n");
  ASSERT_EQ(f.events,
            (std::vector<Event>{Event::kEcho, Event::kStatus, Event::kTimestamp, Event::kScan}));
  EXPECT_EQ(f.timestamps.back(), 16000000U);
  EXPECT_EQ(f.scan->sensor_timestamp_ms, 16000000U);
  EXPECT_EQ(f.scan->count, 3);
  EXPECT_EQ(f.scan->first_step, 0);
  EXPECT_FALSE(f.scan->has_intensity);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[0], 1.234F);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[1], 5.432F);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[2], 0.023F);  // DMIN itself is a valid range
  EXPECT_EQ(f.scan->codes[2], RangeCode::kValid);
  EXPECT_EQ(f.decoder.counters().checksum_errors, 0U);
}

TEST(ScipDecoder, GoldenMeRangeAndIntensity) {
  Feeder f;
  f.feed("ME0540054000001\n00P\n\nME0540054000000\n99b\nm2@0?\n0CB1DhB\n\n");
  EXPECT_EQ(f.count(Event::kScan), 1);
  EXPECT_TRUE(f.scan->has_intensity);
  EXPECT_EQ(f.scan->first_step, 540);
  EXPECT_EQ(f.scan->count, 1);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[0], 1.234F);
  EXPECT_FLOAT_EQ(f.scan->intensities[0], 5432.0F);
}

TEST(ScipDecoder, GoldenTm1AndUnknownCommand) {
  Feeder f;
  f.feed("TM1\n00P\n4SAF>\n\n");
  ASSERT_EQ(f.events, (std::vector<Event>{Event::kEcho, Event::kStatus, Event::kTimestamp,
                                          Event::kReplyEnd}));
  EXPECT_EQ(f.timestamps.back(), 0x123456U);
  EXPECT_EQ(f.decoder.echo().time_mode, 1);
  EXPECT_TRUE(f.decoder.reply_intact());
  f.events.clear();
  f.feed("XX\n0Ee\n\n");
  ASSERT_EQ(f.events, (std::vector<Event>{Event::kEcho, Event::kStatus, Event::kReplyEnd}));
  EXPECT_EQ(f.decoder.echo().command, Command::kUnknown);
  EXPECT_EQ(f.statuses.back(), Status::kUndefinedCommand2);
  EXPECT_EQ(f.decoder.status_code(), "0E");
}

TEST(ScipDecoder, Tm1ChecksumIsVerified) {
  Feeder f;
  f.feed("TM1\n00P\n4SAF?\n\n");  // '?' instead of '>'
  EXPECT_EQ(f.count(Event::kTimestamp), 0);
  EXPECT_EQ(f.count(Event::kReplyEnd), 1);
  EXPECT_FALSE(f.decoder.reply_intact());
  EXPECT_EQ(f.decoder.counters().checksum_errors, 1U);
}

TEST(ScipDecoder, StatusChecksumIsVerified) {
  Feeder f;
  f.feed("QT\n00Q\n\n");
  EXPECT_EQ(f.count(Event::kStatus), 0);
  EXPECT_EQ(f.count(Event::kReplyEnd), 1);
  EXPECT_FALSE(f.decoder.reply_intact());
  EXPECT_EQ(f.decoder.counters().checksum_errors, 1U);
  // "0L" with its checksum reads as abnormal state, not as success (urg_library's strtol bug).
  f.feed("QT\n0Ll\n\n");
  ASSERT_EQ(f.statuses.size(), 1U);
  EXPECT_EQ(f.statuses.back(), Status::kAbnormalState);
  EXPECT_TRUE(f.decoder.reply_intact());
}

TEST(ScipDecoder, GoldenVersionCapture) {
  Feeder f;
  f.feed(
      "VV\n00P\nVEND:Hokuyo Automatic Co.,Ltd.;[\nPROD:SOKUIKI Sensor "
      "URG-04LX-UG01(Simple-URG);[\nFIRM:3.4.03(17/Dec./2012);T\nPROT:SCIP 2.0;N\nSERI:H1510998;"
      "V\n\n");
  ASSERT_EQ(f.params.size(), 5U);
  EXPECT_EQ(f.params[0],
            (std::pair<std::string, std::string>{"VEND", "Hokuyo Automatic Co.,Ltd."}));
  EXPECT_EQ(f.params[1].second, "SOKUIKI Sensor URG-04LX-UG01(Simple-URG)");
  EXPECT_EQ(f.params[2].second, "3.4.03(17/Dec./2012)");
  EXPECT_EQ(f.params[3].second, "SCIP 2.0");
  EXPECT_EQ(f.params[4], (std::pair<std::string, std::string>{"SERI", "H1510998"}));
  EXPECT_TRUE(f.decoder.reply_intact());
  EXPECT_EQ(f.events.back(), Event::kReplyEnd);
}

TEST(ScipDecoder, ParameterChecksumExcludesSemicolonAndIsVerified) {
  Feeder f;
  f.feed("PP\n00P\nMODL:UTM-30LX-EW;I\nDMIN:23;7\nDMAX:60000;K\nNEWKEY:x;" +
         std::string(1, checksum("NEWKEY:x")) + "\n\n");
  ASSERT_EQ(f.params.size(), 3U);  // DMAX's checksum is J, not K
  EXPECT_EQ(f.params[2].first, "NEWKEY");
  EXPECT_EQ(f.decoder.counters().checksum_errors, 1U);
  EXPECT_FALSE(f.decoder.reply_intact());
}

TEST(ScipDecoder, FullMdAndMeScans) {
  for (const bool intensity : {false, true}) {
    Feeder f;
    const std::string data = full_md_data(1081, intensity);
    const std::string reply =
        data_reply(intensity ? "ME0000108001000" : "MD0000108001000", 123456, data);
    // 50 full lines + one of 43 (MD); 101 + one of 22 (ME).
    EXPECT_EQ(data.size(), intensity ? 101U * 64 + 22 : 50U * 64 + 43);
    f.feed(reply);
    ASSERT_EQ(f.count(Event::kScan), 1);
    EXPECT_EQ(f.scan->count, 1081);
    for (std::size_t i = 0; i < 1081; ++i) {
      ASSERT_FLOAT_EQ(f.scan->ranges_m[i], static_cast<float>(100 + i * 17 % 30000) * 0.001F);
      if (intensity) {
        ASSERT_FLOAT_EQ(f.scan->intensities[i], static_cast<float>(i * 5));
      }
    }
  }
}

TEST(ScipDecoder, CorruptedLineDropsOnlyThatScan) {
  Feeder f;
  const std::string data = full_md_data(1081, false);
  std::string bad = data_reply("MD0000108001000", 1, data);
  bad[200] = bad[200] == 'A' ? 'B' : 'A';  // inside the fourth line
  f.feed(bad);
  f.feed(data_reply("MD0000108001000", 26, data));
  EXPECT_EQ(f.count(Event::kScanDropped), 1);
  EXPECT_EQ(f.count(Event::kScan), 1);
  EXPECT_EQ(f.decoder.counters().checksum_errors, 1U);
  EXPECT_EQ(f.decoder.counters().scans_dropped, 1U);
  EXPECT_EQ(f.scan->sensor_timestamp_ms, 26U);
}

TEST(ScipDecoder, ResynchronisesAfterGarbage) {
  Feeder f;
  f.feed("\x01\x02garbage\n1234\n;;;;\n");
  f.feed(std::string(300, 'x') + "\n");  // over-long line
  f.feed("MD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n\n");
  EXPECT_EQ(f.count(Event::kScan), 1);
  EXPECT_EQ(f.decoder.counters().garbage_lines, 4U);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[1], 5.432F);
}

TEST(ScipDecoder, MidScanStartIsDrainedThenDecodes) {
  Feeder f;
  const std::string data = full_md_data(1081, false);
  const std::string reply = data_reply("MD0000108001000", 5, data);
  f.feed(reply.substr(1000));  // connected in the middle of a scan
  f.feed(reply);
  EXPECT_EQ(f.count(Event::kScan), 1);
  EXPECT_EQ(f.scan->sensor_timestamp_ms, 5U);
}

TEST(ScipDecoder, LostTerminatorIsDetectedAtTheNextEcho) {
  Feeder f;
  std::string first = "MD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n";  // no empty line
  f.feed(first);
  f.feed("MD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n\n");
  EXPECT_EQ(f.count(Event::kEcho), 2);
  EXPECT_EQ(f.count(Event::kScan), 1);  // the first one lost its end and is dropped
  EXPECT_EQ(f.decoder.counters().scans_dropped, 1U);
  // The same for an acknowledgement that lost its empty line.
  Feeder g;
  g.feed("QT\n00P\nVV\n00P\nPROT:SCIP 2.0;N\n\n");
  EXPECT_EQ(g.count(Event::kEcho), 2);
  EXPECT_EQ(g.params.size(), 1U);
}

TEST(ScipDecoder, AcceptsCrLfAndCr) {
  for (const std::string eol : {"\r\n", "\r"}) {
    Feeder f;
    const std::string data = full_md_data(1081, true);
    f.feed(data_reply("ME0000108001000", 77, data, eol));
    f.feed("TM1" + eol + "00P" + eol + "4SAF>" + eol + eol);
    EXPECT_EQ(f.count(Event::kScan), 1);
    EXPECT_EQ(f.timestamps.back(), 0x123456U);
    EXPECT_EQ(f.decoder.counters().checksum_errors, 0U);
  }
}

TEST(ScipDecoder, ErrorCodesBelowDminAndAboveDmax) {
  Feeder f;
  f.decoder.set_range_limits(23, 60000);
  std::string data = enc(1, 3) + enc(2, 3) + enc(3, 3) + enc(4, 3) + enc(5, 3) + enc(0, 3) +
                     enc(22, 3) + enc(23, 3) + enc(60001, 3);
  f.feed(data_reply("MD0000000800000", 1, data));
  ASSERT_EQ(f.count(Event::kScan), 1);
  const RangeCode expected[] = {
      RangeCode::kNoObject,   RangeCode::kTooNear, RangeCode::kInterference,
      RangeCode::kOutOfRange, RangeCode::kOther,   RangeCode::kOther,
      RangeCode::kOther,      RangeCode::kValid,   RangeCode::kOutOfRange};
  for (std::size_t i = 0; i < 9; ++i) {
    EXPECT_EQ(f.scan->codes[i], expected[i]) << i;
    EXPECT_EQ(std::isnan(f.scan->ranges_m[i]), expected[i] != RangeCode::kValid) << i;
    EXPECT_EQ(f.scan->valid(i), expected[i] == RangeCode::kValid);
  }
}

TEST(ScipDecoder, MultiEchoRecords) {
  Feeder f;
  // step 0: one echo; step 1: three echoes; step 2: two echoes with '&' across a line break.
  std::string data = enc(1000, 3) + enc(2000, 3) + "&" + enc(2100, 3) + "&" + enc(2200, 3) +
                     enc(3000, 3) + "&" + enc(3100, 3);
  f.feed(data_reply("ND0000000200000", 9, data));
  ASSERT_EQ(f.count(Event::kScan), 1);
  EXPECT_EQ(f.scan->count, 3);
  EXPECT_EQ(f.scan->echoes, 3);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[0], 1.0F);
  EXPECT_TRUE(std::isnan(f.scan->extra_echoes_m[0][0]));
  EXPECT_FLOAT_EQ(f.scan->ranges_m[1], 2.0F);
  EXPECT_FLOAT_EQ(f.scan->extra_echoes_m[1][0], 2.1F);
  EXPECT_FLOAT_EQ(f.scan->extra_echoes_m[1][1], 2.2F);
  EXPECT_FLOAT_EQ(f.scan->extra_echoes_m[2][0], 3.1F);
  EXPECT_TRUE(std::isnan(f.scan->extra_echoes_m[2][1]));

  // With intensity (NE): range, intensity [& range, intensity]; a long record wraps lines.
  Feeder g;
  std::string ne;
  for (int i = 0; i < 20; ++i) {
    ne += enc(static_cast<std::uint32_t>(500 + i), 3) + enc(static_cast<std::uint32_t>(i), 3) +
          "&" + enc(static_cast<std::uint32_t>(900 + i), 3) + enc(7, 3);
  }
  g.feed(data_reply("NE0000001900000", 9, ne));
  ASSERT_EQ(g.count(Event::kScan), 1);
  EXPECT_FLOAT_EQ(g.scan->ranges_m[19], 0.519F);
  EXPECT_FLOAT_EQ(g.scan->intensities[19], 19.0F);
  EXPECT_FLOAT_EQ(g.scan->extra_echoes_m[19][0], 0.919F);
}

TEST(ScipDecoder, RejectsWrongLengthsAndAmpersandsOutsideMultiEcho) {
  Feeder f;
  f.feed(data_reply("MD0000000200000", 1, enc(1, 3) + enc(2, 3)));  // one value short
  f.feed(data_reply("MD0000000200000", 1, enc(1, 3) + enc(2, 3) + enc(3, 3) + enc(4, 3)));
  f.feed(data_reply("MD0000000200000", 1, enc(100, 3) + "&" + enc(2, 3) + enc(3, 3)));
  EXPECT_EQ(f.count(Event::kScan), 0);
  EXPECT_EQ(f.count(Event::kScanDropped), 3);
}

TEST(ScipDecoder, EchoCarriesTagAndRequest) {
  Feeder f;
  f.feed("MD0044072502103;F0042\n00P\n\n");
  const Echo& e = f.decoder.echo();
  EXPECT_EQ(e.tag, "F0042");
  EXPECT_TRUE(e.request_valid);
  EXPECT_EQ(e.request.start_step, 44);
  EXPECT_EQ(e.request.end_step, 725);
  EXPECT_EQ(e.request.cluster, 2);
  EXPECT_EQ(e.request.interval, 1);
  EXPECT_EQ(e.request.scans, 3);
}

TEST(ScipDecoder, RandomBytesNeverBreakFraming) {
  Feeder f;
  std::mt19937 rng(11);
  std::string noise;
  for (int i = 0; i < 20000; ++i) noise.push_back(static_cast<char>(rng() & 0xff));
  f.feed(noise);
  f.feed("\n\nMD0000000200000\n99b\nm2@0?\n0CB1Dh00Gi\n\n");
  EXPECT_EQ(f.events.back(), Event::kScan);
  EXPECT_FLOAT_EQ(f.scan->ranges_m[0], 1.234F);
}

}  // namespace
}  // namespace forklift::hokuyo::scip
