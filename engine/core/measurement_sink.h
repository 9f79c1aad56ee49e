// The one door through which the engine sees the world: timestamped measurements, in time
// order. The live simulator and a replayed recording both drive it, so they are interchangeable.
#pragma once

#include "core/types.h"

namespace pipeslam {

class MeasurementSink {
 public:
  virtual ~MeasurementSink() = default;
  virtual void OnImu(RobotId robot, const ImuSample& sample) = 0;
  virtual void OnWheelTicks(RobotId robot, const WheelTicks& ticks) = 0;
  virtual void OnRange(const RangeReading& reading) = 0;
  virtual void OnGps(RobotId robot, const GpsFix& fix) = 0;
  virtual void OnLidar(const LidarScan& scan) = 0;
  virtual void OnBroadcast(RobotId to, const BroadcastMessage& message) = 0;
  virtual void OnStage(const StageEvent& event) = 0;
};

// A sink that drops everything: derive from it to hear only some measurements (a stage
// tracker), or use it as is to drive a reader to its end.
class IgnoringSink : public MeasurementSink {
 public:
  void OnImu(RobotId, const ImuSample&) override {}
  void OnWheelTicks(RobotId, const WheelTicks&) override {}
  void OnRange(const RangeReading&) override {}
  void OnGps(RobotId, const GpsFix&) override {}
  void OnLidar(const LidarScan&) override {}
  void OnBroadcast(RobotId, const BroadcastMessage&) override {}
  void OnStage(const StageEvent&) override {}
};

// Forwards every measurement to several sinks in order (the recorder and the engine, say).
class MeasurementTee final : public MeasurementSink {
 public:
  void Add(MeasurementSink* sink) { sinks_.push_back(sink); }
  void OnImu(RobotId r, const ImuSample& s) override { for (auto* k : sinks_) k->OnImu(r, s); }
  void OnWheelTicks(RobotId r, const WheelTicks& t) override {
    for (auto* k : sinks_) k->OnWheelTicks(r, t);
  }
  void OnRange(const RangeReading& m) override { for (auto* k : sinks_) k->OnRange(m); }
  void OnGps(RobotId r, const GpsFix& f) override { for (auto* k : sinks_) k->OnGps(r, f); }
  void OnLidar(const LidarScan& s) override { for (auto* k : sinks_) k->OnLidar(s); }
  void OnBroadcast(RobotId to, const BroadcastMessage& m) override {
    for (auto* k : sinks_) k->OnBroadcast(to, m);
  }
  void OnStage(const StageEvent& e) override { for (auto* k : sinks_) k->OnStage(e); }

 private:
  std::vector<MeasurementSink*> sinks_;
};

}  // namespace pipeslam
