"""Simulated actions for trying plans without a robot: say, wait, goto, sense.

They take time on the run's clock (so a virtual clock runs them in no real time) and log what
a robot would do. Bind them by name from a bindings file::

    actions:
      say_*: demo.say        # say_hello -> text "hello"
      wait_*: demo.wait      # wait_30   -> 30 seconds
      goto_*: demo.goto      # goto_A    -> target "A"
"""

from __future__ import annotations

from pnpy.runtime.actions import Action, Param


class Say(Action):
    """Speak ``text``: takes a time proportional to its number of words."""

    params = {
        "text": Param(str, default="", doc="what to say (from the name: say_hello -> 'hello')"),
        "phrase": Param(str, default="", doc="the same as text (YAML plans' `params: {phrase: ...}`)"),
        "words_per_second": Param(float, default=2.5, doc="speaking rate"),
    }
    positional = ("text",)
    timeout = 60.0

    def on_start(self) -> None:
        text = self.args.text or self.args.phrase
        words = max(1, len(text.replace("_", " ").split()))
        self.duration = max(0.4, words / self.args.words_per_second)
        self.log.info("say: %s", text)

    def on_step(self) -> None:
        self.feedback(progress=min(1.0, self.elapsed / self.duration))
        if self.elapsed >= self.duration:
            self.succeed()


class Wait(Action):
    """Do nothing for ``seconds`` (``wait_30``: 30 s)."""

    params = {"seconds": Param(float, doc="how long to wait")}
    positional = ("seconds",)

    def on_step(self) -> None:
        if self.elapsed >= self.args.seconds:
            self.succeed()


class Goto(Action):
    """Drive to ``target`` at ``speed`` m/s over ``distance`` m (simulated odometry)."""

    params = {
        "target": Param(str, doc="where to go (from the name: goto_A -> 'A')"),
        "speed": Param(float, default=0.5, doc="m/s"),
        "distance": Param(float, default=3.0, doc="metres to the target"),
    }
    positional = ("target",)
    timeout = 120.0

    def on_start(self) -> None:
        if not self.args.speed > 0:
            self.fail("speed must be > 0")
            return
        self.log.info("goto %s (%.1f m at %.2f m/s)", self.args.target, self.args.distance, self.args.speed)

    def on_step(self) -> None:
        travelled = self.elapsed * self.args.speed
        self.feedback(progress=min(1.0, travelled / self.args.distance) if self.args.distance else 1.0)
        if travelled >= self.args.distance:
            if self.kb is not None:
                self.kb.set(f"at_{self.args.target}", True)
            self.succeed()

    def on_stop(self, status: str, reason: str | None) -> None:
        if status != "finished":
            self.log.info("goto %s: stopping the base (%s)", self.args.target, reason or status)


class GotoPose(Action):
    """Drive to the pose (x, y) in metres from the origin (``gotoPose_3_1``), at ``speed`` m/s."""

    params = {
        "x": Param(float, doc="metres east"),
        "y": Param(float, doc="metres north"),
        "speed": Param(float, default=0.5, doc="m/s"),
    }
    positional = ("x", "y")
    timeout = 120.0

    def on_start(self) -> None:
        self.distance = (self.args.x**2 + self.args.y**2) ** 0.5
        self.log.info("goto (%.1f, %.1f)", self.args.x, self.args.y)

    def on_step(self) -> None:
        if self.elapsed * self.args.speed >= self.distance:
            self.succeed()


class GotoExhibit(Action):
    """Guide visitors to exhibit number ``exhibit`` (``gotoExhibit_3``), a fixed walk."""

    params = {"exhibit": Param(int, doc="the exhibit's number"), "seconds": Param(float, default=8.0)}
    positional = ("exhibit",)

    def on_step(self) -> None:
        if self.elapsed >= self.args.seconds:
            self.succeed()


class Lights(Action):
    """Set the robot's lights to ``mode`` (``lights_blink``) for ``seconds``."""

    params = {"mode": Param(str, doc="on, off, blink..."), "seconds": Param(float, default=1.0)}
    positional = ("mode",)

    def on_step(self) -> None:
        if self.elapsed >= self.args.seconds:
            self.succeed()


class Sense(Action):
    """Read a simulated sensor: set fluent ``fluent`` to ``value`` after ``seconds``, then finish."""

    params = {
        "fluent": Param(str, doc="the fluent to set"),
        "value": Param(bool, default=True),
        "seconds": Param(float, default=0.5),
    }
    positional = ("fluent",)

    def on_step(self) -> None:
        if self.elapsed >= self.args.seconds:
            if self.kb is not None:
                self.kb.set(self.args.fluent, self.args.value)
            self.succeed()
