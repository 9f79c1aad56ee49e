// Runs in the background on a bounded pool of workers, each with a live channel that the event
// stream reads. The server stays responsive: HTTP threads only enqueue, look up and read.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "run_store.h"

namespace pipeslam {

struct LiveEvent {
  long seq = 0;
  std::string type;  // status, progress, phase, frame
  nlohmann::json data;
};

// The events of one run. Keeps the last events (and always the newest of each type) so that a
// client joining late sees where the run stands.
class LiveChannel {
 public:
  void Publish(const std::string& type, nlohmann::json data);
  // Events after seq `after`; waits up to timeout for one. closed: no more will come.
  std::vector<LiveEvent> Wait(long after, std::chrono::milliseconds timeout, bool* closed);
  void Close();

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<LiveEvent> events_;
  std::map<std::string, LiveEvent> latest_;
  long seq_ = 0;
  bool closed_ = false;
};

struct RunJob {
  std::string id;
  std::filesystem::path dir;
  nlohmann::json request;  // the validated POST body
};

struct JobResult {
  std::string status = "finished";  // finished | failed | cancelled
  std::string message;
  nlohmann::json figures = nlohmann::json::object();
};

class JobContext {
 public:
  JobContext(std::shared_ptr<LiveChannel> channel, const std::atomic<bool>* cancel)
      : channel_(std::move(channel)), cancel_(cancel) {}
  void Publish(const std::string& type, nlohmann::json data) { channel_->Publish(type, std::move(data)); }
  bool Cancelled() const { return cancel_->load(); }

 private:
  std::shared_ptr<LiveChannel> channel_;
  const std::atomic<bool>* cancel_;
};

using RunFunction = std::function<JobResult(const RunJob&, JobContext&)>;

struct QueueFull : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class RunManager {
 public:
  RunManager(RunStore& store, RunFunction run, int workers, std::size_t max_queued);
  ~RunManager();  // cancels what runs, drops the queue (marked interrupted), joins
  RunManager(const RunManager&) = delete;
  RunManager& operator=(const RunManager&) = delete;

  // The run must already be in the store as "queued". Throws QueueFull.
  void Submit(RunJob job);
  // Cancels a queued or running run; false if it is neither.
  bool Cancel(const std::string& id);
  bool Active(const std::string& id) const;  // queued or running
  std::shared_ptr<LiveChannel> Channel(const std::string& id) const;
  void Forget(const std::string& id);  // drop the channel of a deleted run

 private:
  void Work();
  // The folder's status.json (what an index rebuilt from the folders reads).
  static void RecordInFolder(const std::filesystem::path& dir, const std::string& status, const std::string& message);

  RunStore& store_;
  RunFunction run_;
  std::size_t max_queued_;
  mutable std::mutex mutex_;
  std::condition_variable work_;
  std::deque<RunJob> queue_;
  std::map<std::string, std::shared_ptr<LiveChannel>> channels_;
  std::map<std::string, std::shared_ptr<std::atomic<bool>>> running_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace pipeslam
