#include "run_manager.h"

#include <algorithm>
#include <cstdio>

namespace pipeslam {

namespace {
constexpr std::size_t kKeptEvents = 256;
}

void LiveChannel::Publish(const std::string& type, nlohmann::json data) {
  {
    std::lock_guard lock(mutex_);
    LiveEvent e{++seq_, type, std::move(data)};
    latest_[type] = e;
    events_.push_back(std::move(e));
    while (events_.size() > kKeptEvents) events_.pop_front();
  }
  changed_.notify_all();
}

std::vector<LiveEvent> LiveChannel::Wait(long after, std::chrono::milliseconds timeout, bool* closed) {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, timeout, [&] { return closed_ || seq_ > after; });
  std::vector<LiveEvent> out;
  if (!events_.empty() && events_.front().seq > after + 1) {
    // The client missed events that were dropped: give it the newest of each type first.
    for (const auto& [type, e] : latest_) {
      if (e.seq > after && e.seq < events_.front().seq) out.push_back(e);
    }
    std::sort(out.begin(), out.end(), [](const LiveEvent& a, const LiveEvent& b) { return a.seq < b.seq; });
  }
  for (const LiveEvent& e : events_) {
    if (e.seq > after) out.push_back(e);
  }
  *closed = closed_ && (out.empty() || out.back().seq == seq_);
  return out;
}

void LiveChannel::Close() {
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

RunManager::RunManager(RunStore& store, RunFunction run, int workers, std::size_t max_queued)
    : store_(store), run_(std::move(run)), max_queued_(max_queued) {
  for (int i = 0; i < std::max(1, workers); ++i) workers_.emplace_back([this] { Work(); });
}

RunManager::~RunManager() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    for (auto& [id, flag] : running_) flag->store(true);
    for (const RunJob& job : queue_) {
      store_.SetStatus(job.id, "interrupted", "the server stopped before this run started");
      RecordInFolder(job.dir, "interrupted", "the server stopped before this run started");
    }
    queue_.clear();
  }
  work_.notify_all();
  for (std::thread& t : workers_) t.join();
}

void RunManager::RecordInFolder(const std::filesystem::path& dir, const std::string& status,
                                const std::string& message) {
  if (dir.empty()) return;
  try {
    WriteRunStatus(dir, status, message);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: cannot record the run's status: %s\n", dir.string().c_str(), e.what());
  }
}

void RunManager::Submit(RunJob job) {
  {
    std::lock_guard lock(mutex_);
    if (queue_.size() >= max_queued_) {
      throw QueueFull(std::to_string(queue_.size()) + " runs are already waiting; try again later");
    }
    auto channel = std::make_shared<LiveChannel>();
    channel->Publish("status", {{"status", "queued"}});
    RecordInFolder(job.dir, "queued", "");
    channels_[job.id] = channel;
    queue_.push_back(std::move(job));
  }
  work_.notify_one();
}

bool RunManager::Cancel(const std::string& id) {
  std::shared_ptr<LiveChannel> channel;
  std::filesystem::path dir;
  {
    std::lock_guard lock(mutex_);
    if (auto it = running_.find(id); it != running_.end()) {
      it->second->store(true);
      return true;
    }
    const auto it = std::find_if(queue_.begin(), queue_.end(), [&](const RunJob& j) { return j.id == id; });
    if (it == queue_.end()) return false;
    dir = it->dir;
    queue_.erase(it);
    channel = channels_[id];
  }
  RecordInFolder(dir, "cancelled", "cancelled before it started");
  store_.SetStatus(id, "cancelled", "cancelled before it started");
  if (channel) {
    channel->Publish("status", {{"status", "cancelled"}});
    channel->Close();
  }
  return true;
}

bool RunManager::Active(const std::string& id) const {
  std::lock_guard lock(mutex_);
  if (running_.count(id)) return true;
  return std::any_of(queue_.begin(), queue_.end(), [&](const RunJob& j) { return j.id == id; });
}

std::shared_ptr<LiveChannel> RunManager::Channel(const std::string& id) const {
  std::lock_guard lock(mutex_);
  const auto it = channels_.find(id);
  return it == channels_.end() ? nullptr : it->second;
}

void RunManager::Forget(const std::string& id) {
  std::lock_guard lock(mutex_);
  channels_.erase(id);
}

void RunManager::Work() {
  for (;;) {
    RunJob job;
    std::shared_ptr<std::atomic<bool>> cancel = std::make_shared<std::atomic<bool>>(false);
    std::shared_ptr<LiveChannel> channel;
    {
      std::unique_lock lock(mutex_);
      work_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      running_[job.id] = cancel;
      channel = channels_[job.id];
    }
    RecordInFolder(job.dir, "running", "");
    store_.SetStatus(job.id, "running");
    channel->Publish("status", {{"status", "running"}});
    JobContext context(channel, cancel.get());
    JobResult result;
    try {
      result = run_(job, context);
    } catch (const std::exception& e) {
      result.status = "failed";
      result.message = e.what();
    }
    bool stopping = false;
    {
      std::lock_guard lock(mutex_);
      running_.erase(job.id);
      stopping = stopping_;
    }
    if (stopping && result.status == "cancelled") {
      result.status = "interrupted";
      result.message = "the server stopped while this run was running";
    }
    // The folder first: once the index says the run ended, a client may delete the folder.
    RecordInFolder(job.dir, result.status, result.message);
    store_.SetStatus(job.id, result.status, result.message, result.figures);
    channel->Publish("status", {{"status", result.status}, {"message", result.message}, {"figures", result.figures}});
    channel->Close();
  }
}

}  // namespace pipeslam
