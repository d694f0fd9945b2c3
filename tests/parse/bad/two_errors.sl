color f(color Kd = color(0.8))
{
    float a = 1 +;
    float b = 2;
    return Kd * b.q;
}
