#pragma once
// Answers the next modal QMessageBox of a test: polls every 50 ms (inside the dialog's own
// event loop) until one is shown, then lets `act` click it. A fixed single-shot delay either
// fires before the box exists on a loaded machine (and the dialog then waits for ctest's
// timeout) or wastes time; polling with a deadline does neither.
#include <QApplication>
#include <QMessageBox>
#include <QTimer>

#include <functional>

namespace guitest {

/// `act` gets the box and clicks one of its buttons. After `timeoutMs` without a box the
/// polling stops (the caller's "was it asked" flag then stays false and its test fails).
inline void answerNextMessageBox(QObject* context, std::function<void(QMessageBox*)> act, int timeoutMs = 20000) {
  auto* timer = new QTimer(context);  // owned by `context`: gone with it
  timer->setInterval(50);
  QObject::connect(timer, &QTimer::timeout, context, [timer, waited = 0, act = std::move(act), timeoutMs]() mutable {
    waited += 50;
    auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget());
    if (!box && waited < timeoutMs) return;
    timer->stop();
    timer->deleteLater();
    if (box) act(box);
  });
  timer->start();
}

}  // namespace guitest
