#pragma once
// Cursors of the Mesh Painter (thesis C.3.2, 3.5.2.2), drawn into pixmaps at the screen's
// device pixel ratio so they stay sharp on high-DPI displays.
#include <QCursor>

namespace painter_gui {

/// White translucent circle of the brush's on-screen diameter (Fig. C.10).
QCursor brushCursor(double diameterPx, double devicePixelRatio);
/// The same circle with an X through it (Fig. C.11).
QCursor eraserCursor(double diameterPx, double devicePixelRatio);
/// Paint bucket for the flood fill tool.
QCursor bucketCursor(double devicePixelRatio);
/// Bright red stop sign with an X: the current slice is out of the brush range (3.5.2.2).
QCursor stopCursor(double devicePixelRatio);

}  // namespace painter_gui
